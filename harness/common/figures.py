"""Writing a matplotlib figure: the PNG appears whole or not at all, and the figure scripts
of the docs share one command line."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from matplotlib.figure import Figure

DPI = 120


def save_png(fig: Figure, path: Path | str, dpi: int = DPI, tight: bool = True) -> Path:
    """Write ``fig`` to ``path`` through a temporary file, so that a reader never sees half."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=dpi, bbox_inches="tight" if tight else None)
    tmp.replace(path)
    return path


def figure_script(
    draw: Callable[..., Any], description: str, default: str, argv: list[str] | None = None
) -> int:
    """``python -m MODULE [OUT.png]``: ``draw(path=OUT)`` with ``default`` as the file."""
    parser = argparse.ArgumentParser(description=description)
    parser.add_argument("out", nargs="?", default=default, help="PNG file")
    args = parser.parse_args(argv)
    draw(path=args.out)
    print(f"wrote {args.out}")
    return 0
