"""The bandwidth map (Fig. 8) of ``harness bandwidth`` and ``harness reproduce fig8``: the
cells as a heat map, compared with the paper's 100 % boundary and with ``ankle-pd``'s map.

:func:`bandwidth_map` is the one function both commands draw their PNG with (through
:mod:`harness.reports.plots`); :func:`full_outline` is the outline of a map's 100 % cells
along cell edges. matplotlib's object API (``Figure``, no pyplot).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import colormaps, patheffects
from matplotlib.artist import Artist
from matplotlib.axes import Axes
from matplotlib.colors import BoundaryNorm, ListedColormap
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Patch

from harness.common.figures import save_png
from harness.reproduce import paper

# The bandwidth map's colours: ten bands of 10 % below 100 % (light to dark), and 100 %
# itself, the paper's "red area", darkest. Edges as fractions.
RATE_EDGES = [*(k / 10 for k in range(10)), 0.99999, 1.00001]
RATE_COLOURS = [
    *(colormaps["YlOrRd"](x) for x in np.linspace(0.0, 0.78, 10)),
    "#5c0011",
]
# Cells at least this wide and high (points) get their percentage written in them; smaller
# ones (the paper's 28 x 28 grid) only the colour bar.
MIN_LABELLED_CELL_PT = 15.0
# The outlines, each with a white rim, so that they show on the light and the dark cells.
_RIM = [patheffects.withStroke(linewidth=4.2, foreground="w")]
PAPER_STYLE: dict[str, Any] = {
    "color": "#1f5fd6",
    "ls": (0, (4, 1.5)),
    "lw": 2.2,
    "marker": "o",
    "ms": 5,
    "path_effects": _RIM,
}
REFERENCE_STYLE: dict[str, Any] = {
    "color": "#00a884",
    "ls": (0, (1.2, 1.2)),
    "lw": 2.6,
    "path_effects": _RIM,
}
OWN_STYLE: dict[str, Any] = {"color": "k", "ls": "-", "lw": 2.0, "path_effects": _RIM}
# The reference map drawn by default, :func:`ankle_pd_reference`: ankle-pd's map at the quick
# scale, shipped in harness/reproduce/data/ (its README says how it was made).
SHIPPED = "shipped"
ANKLE_PD_MAP = "fig8_ankle-pd_quick.csv"
ANKLE_PD_SOURCE = "shipped map: quick grid, 0-0.27 Hz by 0.03 Hz, 20°, 2 seeds"


@dataclass(frozen=True)
class ReferenceMap:
    """Another controller's bandwidth map, whose 100 % outline the map is compared with.

    ``cells`` is a cells.csv table (``fx_hz``, ``fy_hz``, ``mx_deg``, ``my_deg``,
    ``success_rate``, ``full``); ``source`` says in the legend where it comes from.
    """

    controller: str
    cells: pd.DataFrame
    source: str

    def matches(self, cells: pd.DataFrame) -> bool:
        """Whether ``cells`` has the same frequencies on both axes and the same magnitudes."""
        return _same_grid(cells, self.cells)


def _values(cells: pd.DataFrame, column: str) -> np.ndarray:
    return np.unique(cells[column].to_numpy(dtype=float))


def _same_grid(a: pd.DataFrame, b: pd.DataFrame) -> bool:
    for column in ("fx_hz", "fy_hz", "mx_deg", "my_deg"):
        if column not in a.columns or column not in b.columns:
            return False
        x, y = _values(a, column), _values(b, column)
        if x.shape != y.shape or not np.allclose(x, y, rtol=0.0, atol=1e-9):
            return False
    return True


def cell_grid(cells: pd.DataFrame, column: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f_x values, f_y values, Z[i_fy, i_fx]) of a cells table."""
    # pivot, not pivot_table: a row or column of NaN cells (nothing passed) must stay.
    table = cells.pivot(index="fy_hz", columns="fx_hz", values=column)
    table = table.sort_index().sort_index(axis=1)
    z = table.to_numpy(dtype=float)
    return table.columns.to_numpy(float), table.index.to_numpy(float), z


def cell_edges(values: np.ndarray, half_width: float = 0.005) -> np.ndarray:
    """Edges of the cells centred on the sorted grid ``values``: half-way between
    neighbours, and half a neighbour's step beyond the ends (``half_width`` for one value)."""
    v = np.asarray(values, dtype=float)
    if v.size == 1:
        return np.array([v[0] - half_width, v[0] + half_width])
    mid = (v[:-1] + v[1:]) / 2
    return np.r_[v[0] - (v[1] - v[0]) / 2, mid, v[-1] + (v[-1] - v[-2]) / 2]


def full_mask(cells: pd.DataFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(f_x values, f_y values, M[i_fy, i_fx]): True where every trial of the cell stood
    (``full``; without that column, a success rate of 1)."""
    if "full" in cells.columns:
        fx, fy, z = cell_grid(cells.assign(_full=cells["full"].astype(float)), "_full")
        return fx, fy, np.nan_to_num(z, nan=0.0) == 1.0
    fx, fy, z = cell_grid(cells, "success_rate")
    return fx, fy, np.nan_to_num(z, nan=0.0) >= 1.0


def outline(mask: np.ndarray, x_edges: np.ndarray, y_edges: np.ndarray) -> list[np.ndarray]:
    """The outline of the True cells of ``mask[j, i]`` (cell i spans ``x_edges[i:i + 2]``, j
    ``y_edges[j:j + 2]``): closed loops of corner points (the first repeated at the end),
    along cell edges, not interpolated. Cells that touch only at a corner are separate loops;
    a hole is a loop of its own."""
    ny, nx = mask.shape
    # Each True cell's sides counter-clockwise; a side shared by two True cells is not kept.
    out: dict[tuple[int, int], list[tuple[int, int]]] = {}
    for j, i in zip(*np.nonzero(mask), strict=True):
        corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)]
        neighbours = [(i, j - 1), (i + 1, j), (i, j + 1), (i - 1, j)]
        for k, (ni, nj) in enumerate(neighbours):
            if 0 <= ni < nx and 0 <= nj < ny and mask[nj, ni]:
                continue
            out.setdefault(corners[k], []).append(corners[(k + 1) % 4])
    loops = []
    while out:
        start = min(out)
        loop = [start]
        here, heading = start, (0, 0)
        while True:
            ends = out[here]
            # Where two loops meet at a corner, turn left: the loop keeps to its own cells.
            end = max(ends, key=partial(_turn, heading, here))
            ends.remove(end)
            if not ends:
                del out[here]
            heading = (end[0] - here[0], end[1] - here[1])
            here = end
            if here == start:
                break
            loop.append(here)
        # Only the corners: drop points where the outline runs straight on.
        corners = [
            p
            for k, p in enumerate(loop)
            if (p[0] - loop[k - 1][0]) * (loop[(k + 1) % len(loop)][1] - p[1])
            != (p[1] - loop[k - 1][1]) * (loop[(k + 1) % len(loop)][0] - p[0])
        ]
        corners.append(corners[0])
        loops.append(np.array([(x_edges[i], y_edges[j]) for i, j in corners], dtype=float))
    return loops


def _turn(heading: tuple[int, int], here: tuple[int, int], end: tuple[int, int]) -> int:
    """Positive for a left turn from ``heading`` towards ``end``, negative for a right one."""
    return heading[0] * (end[1] - here[1]) - heading[1] * (end[0] - here[0])


def full_outline(cells: pd.DataFrame) -> list[np.ndarray]:
    """The outline of a map's 100 % cells in (f_x, f_y) Hz, as :func:`outline` gives it."""
    if not len(cells):
        return []
    fx, fy, mask = full_mask(cells)
    return outline(mask, cell_edges(fx), cell_edges(fy))


def ankle_pd_reference() -> ReferenceMap:
    """``ankle-pd``'s shipped bandwidth map (quick grid, 20°, seeds 0-1), whose 100 % outline
    every bandwidth map on that grid and magnitude is drawn against."""
    with files("harness.reproduce").joinpath("data", ANKLE_PD_MAP).open("r") as f:
        cells = pd.read_csv(f)
    return ReferenceMap("ankle-pd", cells, ANKLE_PD_SOURCE)


def _magnitudes(cells: pd.DataFrame) -> tuple[float, float] | None:
    if "mx_deg" not in cells.columns or "my_deg" not in cells.columns or not len(cells):
        return None
    mx, my = _values(cells, "mx_deg"), _values(cells, "my_deg")
    return (float(mx[0]), float(my[0])) if mx.size == 1 and my.size == 1 else None


def _draw_loops(ax: Axes, loops: list[np.ndarray], label: str, style: dict[str, Any]) -> Line2D:
    handle = Line2D([], [], label=label, **style)
    for loop in loops:
        # Not clipped: an outline along the map's edge would lose half its width.
        ax.plot(loop[:, 0], loop[:, 1], **style, solid_joinstyle="miter", zorder=4, clip_on=False)
    return handle


def _no_line(label: str) -> Line2D:
    return Line2D([], [], ls="none", label=label)


def draw_bandwidth_map(
    cells: pd.DataFrame, title: str = "", reference: ReferenceMap | str | None = SHIPPED
) -> Figure:
    """The bandwidth map as a figure, compared with the paper and a reference controller.

    Each (f_x, f_y) cell is drawn as a cell, coloured by its success rate and, where cells
    are large enough, with the rate written in it; cells of an adaptive map that were
    interpolated, not run, are written in italics. Over it three outlines: this map's 100 %
    cells, the paper's 100 % boundary (:data:`harness.reproduce.paper.BANDWIDTH_FULL_BOUNDARY`,
    points from its text) and the 100 % cells of ``reference`` (by default ``ankle-pd``'s
    shipped quick-grid map), drawn only where it has this map's grid and magnitudes; else
    the legend says it is not drawn. ``reference=None`` leaves that outline out.
    """
    if isinstance(reference, str):
        reference = ankle_pd_reference()
    fx, fy, z = cell_grid(cells, "success_rate") if len(cells) else (np.zeros(0),) * 3
    fig = Figure(figsize=(7.2, 7.0))
    ax = fig.add_subplot()
    fig.subplots_adjust(left=0.1, right=0.97, top=0.9, bottom=0.3)
    cmap = ListedColormap(RATE_COLOURS).with_extremes(bad="0.75")
    norm = BoundaryNorm(RATE_EDGES, cmap.N)
    handles: list[Artist] = []
    if z.size:
        ex, ey = cell_edges(fx), cell_edges(fy)
        mesh = ax.pcolormesh(ex, ey, np.ma.masked_invalid(z), cmap=cmap, norm=norm,
                             edgecolors="w", linewidth=0.4)  # fmt: skip
        ax.set_xlim(ex[0], ex[-1])
        ax.set_ylim(ey[0], ey[-1])
        bar = fig.colorbar(mesh, ax=ax, spacing="uniform", fraction=0.05, pad=0.03,
                           ticks=[*RATE_EDGES[:10], 1.0])  # fmt: skip
        _write_rates(fig, ax, cells, fx, fy, z, ex, ey)  # after the bar has taken its room
        bar.ax.set_yticklabels([f"{round(100 * t)}" for t in RATE_EDGES[:10]] + ["100"])
        bar.set_label("success rate (%), also written in each cell" if _labelled(fig, ax, fx, fy)
                      else "success rate (%)")  # fmt: skip
        loops = full_outline(cells)
        if loops:
            handles.append(_draw_loops(ax, loops, "this map: outline of its 100 % cells",
                                       OWN_STYLE))  # fmt: skip
        else:
            handles.append(_no_line("this map: no cell with 100 %"))
    magnitudes = _magnitudes(cells)
    curve = np.array(paper.BANDWIDTH_FULL_BOUNDARY.points)
    label = "paper, HGP + DQN(λ): 100 % boundary, points read from its text, joined by lines"
    if magnitudes is not None and magnitudes != (paper.TRAINING_MAGNITUDE_DEG.value,) * 2:
        label += f"\n(the paper's map is taken at {paper.TRAINING_MAGNITUDE_DEG.value:g}°)"
    (line,) = ax.plot(curve[:, 0], curve[:, 1], **PAPER_STYLE, zorder=5, label=label)
    line.set_clip_on(True)
    handles.append(line)
    if reference is not None:
        name = reference.controller
        if reference.matches(cells):
            loops = full_outline(reference.cells)
            what = f"{name}: outline of its 100 % cells ({reference.source})"
            handles.append(
                _draw_loops(ax, loops, what, REFERENCE_STYLE) if loops
                else _no_line(f"{name}: no cell with 100 % ({reference.source})")
            )  # fmt: skip
        else:
            handles.append(_no_line(
                f"{name}'s 100 % outline not drawn: its map has another grid or magnitude\n"
                f"({reference.source})"
            ))  # fmt: skip
    if "evaluated" in cells.columns and not cells["evaluated"].astype(bool).all():
        if ax.texts:  # the rates are written: italics mark the interpolated ones
            handles.append(_no_line("rates in italics: cells interpolated, not run"))
        else:
            run = cells[cells["evaluated"].astype(bool)]
            (dots,) = ax.plot(run["fx_hz"], run["fy_hz"], ".", ms=3, color="0.25", zorder=3,
                              label="cells run (the others interpolated)")  # fmt: skip
            handles.append(dots)
    if z.size and np.isnan(z).any():
        handles.append(Patch(color="0.75", label="no trial ran to its end or a fall"))
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(0.0, -0.1), fontsize=8,
              frameon=False, handlelength=3.2)  # fmt: skip
    ax.set_xlabel("roll frequency $f_x$ (Hz)")
    ax.set_ylabel("pitch frequency $f_y$ (Hz)")
    ax.set_title(title or "Success rate", fontsize=10)
    return fig


def _cell_points(fig: Figure, ax: Axes, fx: np.ndarray, fy: np.ndarray) -> float:
    """The smaller side of the smallest cell, in points."""
    box = ax.get_position()
    width, height = fig.get_size_inches()
    x_pt = 72 * width * box.width / max(len(fx), 1)
    y_pt = 72 * height * box.height / max(len(fy), 1)
    return min(x_pt, y_pt)


def _labelled(fig: Figure, ax: Axes, fx: np.ndarray, fy: np.ndarray) -> bool:
    return _cell_points(fig, ax, fx, fy) >= MIN_LABELLED_CELL_PT


def _write_rates(
    fig: Figure,
    ax: Axes,
    cells: pd.DataFrame,
    fx: np.ndarray,
    fy: np.ndarray,
    z: np.ndarray,
    ex: np.ndarray,
    ey: np.ndarray,
) -> None:
    """The success rate in % in each cell, if the cells are large enough to hold it."""
    if not _labelled(fig, ax, fx, fy):
        return
    size = min(9.0, _cell_points(fig, ax, fx, fy) / 2.6)
    run = None
    if "evaluated" in cells.columns:
        run = cell_grid(cells.assign(_run=cells["evaluated"].astype(float)), "_run")[2] == 1.0
    for j in range(len(fy)):
        for i in range(len(fx)):
            x, y = (ex[i] + ex[i + 1]) / 2, (ey[j] + ey[j + 1]) / 2
            value = z[j, i]
            if not np.isfinite(value):
                ax.text(x, y, "–", ha="center", va="center", fontsize=size, color="k")
                continue
            # Light text on the dark bands (from 70 %), dark on the light ones, grey for 0 %.
            colour = "w" if value >= 0.7 else "k" if value > 0 else "0.5"
            ax.text(x, y, _percent(value), ha="center", va="center", fontsize=size,
                    color=colour, zorder=6,
                    style="normal" if run is None or run[j, i] else "italic")  # fmt: skip


def _percent(rate: float) -> str:
    """The rate in % as a whole number; never 100 unless it is 100 %, never 0 unless 0 %
    (an interpolated rate can be anything)."""
    if 0 < rate < 0.005:
        return "<1"
    return f"{min(round(100 * rate), 100 if rate >= 1 else 99):.0f}"


def bandwidth_map(
    cells: pd.DataFrame,
    path: Path,
    title: str = "",
    reference: ReferenceMap | str | None = SHIPPED,
) -> Path:
    """The bandwidth map of :func:`draw_bandwidth_map` as a PNG (``harness bandwidth``'s
    bandwidth.png and ``harness reproduce fig8``'s fig8.png)."""
    return save_png(draw_bandwidth_map(cells, title, reference), path)
