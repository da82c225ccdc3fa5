"""The ``harness`` command line, one module per command group (``main`` holds the group and
the trial commands)."""

from harness.cli.main import main

__all__ = ["main"]
