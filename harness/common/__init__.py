"""Shared plumbing of every layer: one-line errors, atomic writes, output checks, caches and
lazy imports."""
