"""Figures of trials, maps and learning curves."""
