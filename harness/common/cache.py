"""The harness's cache folder (extracted FMUs, the standing reference of the plant)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

CACHE_ENV = "NAO_HARNESS_CACHE"


def cache_dir() -> Path:
    """The harness's cache folder: ``$NAO_HARNESS_CACHE``, else the user cache directory."""
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    if sys.platform.startswith("win"):
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    elif sys.platform == "darwin":
        base = Path.home() / "Library" / "Caches"
    else:
        base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "nao-harness"
