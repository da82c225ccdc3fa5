"""Figures of the sweeps as PNG: bandwidth map (Fig. 8, :mod:`harness.reports.bandwidth`),
magnitude maps (Fig. 9), CoP scatter and bounds (Figs. 6-7).

Drawn with matplotlib's object API (``Figure`` without pyplot), so that no GUI backend is
needed in a worker, a test or a headless machine.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib import colormaps
from matplotlib.artist import Artist
from matplotlib.figure import Figure
from matplotlib.patches import Patch, Rectangle

from harness.common.figures import save_png
from harness.reports.bandwidth import bandwidth_map, draw_bandwidth_map
from harness.reports.bandwidth import cell_grid as _grid
from harness.trials.reward import STABLE_HALF_WIDTHS_M

__all__ = [
    "bandwidth_map",
    "cop_scatter",
    "draw_bandwidth_map",
    "learning_curve",
    "learning_curves",
    "magnitude_maps",
]


def magnitude_maps(
    cells: pd.DataFrame, path_2d: Path, path_3d: Path, title: str = ""
) -> list[Path]:
    """Largest magnitude with 100 % success per cell: a 2-D map and a 3-D surface."""
    fx, fy, z = _grid(cells, "max_magnitude_deg")
    axis = str(cells["axis"].iloc[0]) if len(cells) else ""
    symbol = "$m_y$" if axis == "pitch" else "$m_x$"
    label = f"largest {axis} magnitude {symbol} with 100 % success (deg)"
    fig = Figure(figsize=(6.4, 5.2))
    ax = fig.add_subplot()
    finite = z[np.isfinite(z)]
    vmin, vmax = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if vmax - vmin < 1e-9:
        vmin, vmax = vmin - 1.0, vmax + 1.0
    cmap = colormaps["viridis"].with_extremes(bad="0.85")  # grey: nothing passed, not even 0°
    mesh = ax.pcolormesh(
        fx, fy, np.ma.masked_invalid(z), cmap=cmap, vmin=vmin, vmax=vmax, shading="nearest"
    )
    capped = _grid(cells, "capped")[2] if "capped" in cells.columns else np.zeros_like(z)
    if z.size <= 144:
        # Few cells: the value in each cell says more than iso-lines.
        for j, y in enumerate(fy):
            for i, x in enumerate(fx):
                if not np.isfinite(z[j, i]):
                    ax.text(x, y, "none", ha="center", va="center", fontsize=7, color="0.3")
                    continue
                # Dark text on the bright end of viridis, light text on the dark end.
                bright = (z[j, i] - vmin) / (vmax - vmin) > 0.6
                text = f"≥{z[j, i]:g}" if capped[j, i] == 1 else f"{z[j, i]:.1f}"
                ax.text(x, y, text, ha="center", va="center", fontsize=7,
                        color="k" if bright else "w")  # fmt: skip
    elif z.shape[0] >= 3 and z.shape[1] >= 3 and finite.size >= 9:
        lines = ax.contour(fx, fy, np.nan_to_num(z, nan=0.0), colors="w", linewidths=0.7)
        ax.clabel(lines, fmt="%g°", fontsize=7)
    handles: list[Artist] = []
    if not np.isfinite(z).all():
        handles.append(Patch(color="0.85", label="none: falls even at 0°"))
    if "monotonic" in cells.columns:
        odd = cells[~cells["monotonic"].astype(bool)]
        if len(odd):
            (mark,) = ax.plot(odd["fx_hz"], odd["fy_hz"], "x", color="r", ms=6)
            mark.set_label("not monotonic")
            handles.append(mark)
    if handles:
        ax.legend(handles=handles, loc="lower right", fontsize=7, framealpha=0.85)
    fig.colorbar(mesh, ax=ax).set_label(f"{symbol} (deg)")
    ax.set_xlabel("roll frequency $f_x$ (Hz)")
    ax.set_ylabel("pitch frequency $f_y$ (Hz)")
    ax.set_title(title or label, fontsize=10)
    out = [save_png(fig, path_2d)]

    fig3 = Figure(figsize=(6.4, 5.2))
    ax3 = fig3.add_subplot(projection="3d")
    X, Y = np.meshgrid(fx, fy)
    if z.shape[0] >= 2 and z.shape[1] >= 2:
        # A cell where nothing passed is drawn at 0°: the surface needs every vertex.
        ax3.plot_surface(
            X, Y, np.nan_to_num(z, nan=0.0), cmap="viridis", vmin=vmin, vmax=vmax,
            edgecolor="k", linewidth=0.2,
        )  # fmt: skip
    else:
        ax3.scatter(X.ravel(), Y.ravel(), z.ravel(), c=z.ravel(), cmap="viridis")
    ax3.set_xlabel("$f_x$ (Hz)")
    ax3.set_ylabel("$f_y$ (Hz)")
    ax3.set_zlabel(f"{symbol} (deg)")
    ax3.set_title(title or label, fontsize=10)
    out.append(save_png(fig3, path_3d))
    return out


def cop_scatter(samples: pd.DataFrame, cells: pd.DataFrame, path: Path, title: str = "") -> Path:
    """Left: the sampled (filtered) CoP per frequency over the stable region; right: bounds.

    Horizontal: lateral y (the paper's X, across the feet); vertical: fore-aft x.
    """
    fig = Figure(figsize=(11, 4.8))
    left, right = fig.add_subplot(1, 2, 1), fig.add_subplot(1, 2, 2)
    if len(samples):
        x_d = float(samples["cop_x_desired_m"].iloc[0])
        y_d = float(samples["cop_y_desired_m"].iloc[0])
        hx, hy = STABLE_HALF_WIDTHS_M
        for ax in (left, right):
            ax.add_patch(
                Rectangle((y_d - hy, x_d - hx), 2 * hy, 2 * hx, color="tab:blue", alpha=0.18,
                          label="stable region")
            )  # fmt: skip
            ax.axvline(y_d, color="k", ls="--", lw=0.7)
            ax.axhline(x_d, color="k", ls="--", lw=0.7)
    keys = ["fx_hz", "fy_hz"]
    groups = list(samples.groupby(keys, sort=True)) if len(samples) else []
    colours = [f"C{k % 10}" for k in range(len(groups))]
    for (key, group), colour in zip(groups, colours, strict=True):
        fx, fy = key
        label = f"$f_x$ = $f_y$ = {fx:g} Hz" if fx == fy else f"$f_x$ = {fx:g}, $f_y$ = {fy:g} Hz"
        left.scatter(group["sensors_cop_y_m"], group["sensors_cop_x_m"], s=9, color=colour,
                     alpha=0.7, label=label)  # fmt: skip
        bounds = cells[(cells["fx_hz"] == fx) & (cells["fy_hz"] == fy)]
        if len(bounds):
            b = bounds.iloc[0]
            right.add_patch(
                Rectangle(
                    (b["sensors_cop_y_min_m"], b["sensors_cop_x_min_m"]),
                    b["sensors_cop_y_max_m"] - b["sensors_cop_y_min_m"],
                    b["sensors_cop_x_max_m"] - b["sensors_cop_x_min_m"],
                    fill=False,
                    edgecolor=colour,
                    lw=1.4,
                    label=label,
                )
            )
    for ax, name in ((left, "sampled CoP (filtered)"), (right, "bounds (min/max per axis)")):
        ax.set_xlabel("lateral $y$ (m), the paper's X")
        ax.set_ylabel("fore-aft $x$ (m), the paper's Y")
        ax.set_title(name, fontsize=10)
    if len(samples):
        lo_y = min(samples["sensors_cop_y_m"].min(), cells["sensors_cop_y_min_m"].min())
        hi_y = max(samples["sensors_cop_y_m"].max(), cells["sensors_cop_y_max_m"].max())
        lo_x = min(samples["sensors_cop_x_m"].min(), cells["sensors_cop_x_min_m"].min())
        hi_x = max(samples["sensors_cop_x_m"].max(), cells["sensors_cop_x_max_m"].max())
        pad = 0.1 * max(hi_y - lo_y, hi_x - lo_x, 0.02)
        for ax in (left, right):
            ax.set_xlim(min(lo_y, y_d - hy) - pad, max(hi_y, y_d + hy) + pad)
            ax.set_ylim(min(lo_x, x_d - hx) - pad, max(hi_x, x_d + hx) + pad)
    right.legend(loc="center left", bbox_to_anchor=(1.02, 0.5), fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_png(fig, path)


def learning_curve(curve: pd.DataFrame, path: Path, title: str = "") -> Path:
    """One training run (``harness train dqn``): episode return, standing time and mean true
    CoP error per episode, each with its running mean; episodes that stood are marked."""
    fig = Figure(figsize=(13, 3.8))
    axes = [fig.add_subplot(1, 3, k) for k in (1, 2, 3)]
    episode = curve["episode"].to_numpy(dtype=float) + 1
    stood = curve["success"].astype(bool).to_numpy()
    window = max(1, len(curve) // 30)
    for ax, column, label in zip(
        axes,
        ("return", "end_time_s", "cop_err_true_mean_m"),
        ("episode return", "standing time (s)", "mean CoP error, true (m)"),
        strict=True,
    ):
        values = curve[column].astype(float)
        ax.plot(episode, values, color="tab:blue", lw=0.6, alpha=0.35, label="episode")
        running = values.rolling(window, min_periods=1).mean()
        ax.plot(episode, running, color="tab:blue", lw=1.6, label=f"mean of {window}")
        if stood.any():
            ax.scatter(episode[stood], values[stood], s=10, color="tab:green", zorder=3,
                       label="stood the whole episode")  # fmt: skip
        ax.set_xlabel("episode")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_png(fig, path)


def learning_curves(
    curves: pd.DataFrame, path: Path, column: str, ylabel: str, title: str = ""
) -> Path:
    """Mean over seeds per episode, with a band from the lowest to the highest seed, one line
    per ``label`` (Fig. 4b: one per λ; Fig. 5: one per method)."""
    fig = Figure(figsize=(7.0, 4.4))
    ax = fig.add_subplot()
    for k, (label, group) in enumerate(curves.groupby("label", sort=False)):
        stats = group.groupby("episode")[column].agg(["mean", "min", "max", "count"])
        episode = stats.index.to_numpy(dtype=float) + 1
        colour = f"C{k % 10}"
        seeds = int(group["seed"].nunique())
        ax.plot(episode, stats["mean"], color=colour, lw=1.4, label=f"{label} ({seeds} seeds)")
        ax.fill_between(episode, stats["min"], stats["max"], color=colour, alpha=0.18, lw=0)
    ax.set_xlabel("episode")
    ax.set_ylabel(ylabel)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, title="mean, band: min-max over seeds", title_fontsize=7)
    if title:
        ax.set_title(title, fontsize=10)
    return save_png(fig, path)
