"""Figures of ``harness reproduce`` that the sweep plots (:mod:`harness.reports.plots`) do not draw:
Figs. 6-7 with the CoP bounds against frequency, and Table 1 as bars.

matplotlib's object API (``Figure``, no pyplot), as in :mod:`harness.reports.plots`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from matplotlib.ticker import MaxNLocator

from harness.common.figures import save_png
from harness.reproduce import paper

# The paper's stable region, in this frame: lateral y ± 0.010 m, fore-aft x ± 0.005 m.
STABLE_HALF_WIDTH_M = {
    "y": paper.STABLE_REGION_LATERAL_M.value,
    "x": paper.STABLE_REGION_FORE_AFT_M.value,
}
AXIS_LABELS = {
    "y": "lateral CoP $y$ (m), the paper's X",
    "x": "fore-aft CoP $x$ (m), the paper's Y",
}


def scan_title(figure: str, controller: str, magnitude: float, fy: float | None, seeds: str) -> str:
    """Title of a Fig. 6/7 plot: which figure, controller, platform and seeds."""
    motion = "$f_y$ = $f_x$" if fy is None else f"$f_y$ = {fy:g} Hz"
    return (
        f"Fig. {figure[3:]}, {controller}: CoP per frequency, {motion}, "
        f"$m_x$ = $m_y$ = {magnitude:g}°, {seeds}"
    )


def _frequency_label(fx: float, fy: float) -> str:
    if fx == fy:
        return f"$f_x$ = $f_y$ = {fx:g} Hz"
    return f"$f_x$ = {fx:g} Hz, $f_y$ = {fy:g} Hz"


def _stable_region(ax: Axes, axis: str, desired: float, label: bool) -> None:
    half = STABLE_HALF_WIDTH_M[axis]
    ax.axhspan(desired - half, desired + half, color="tab:blue", alpha=0.15,
               label="stable region (paper)" if label else None)  # fmt: skip
    ax.axhline(desired, color="k", ls="--", lw=0.7, label="desired CoP" if label else None)


def _samples_panel(
    ax: Axes, samples: pd.DataFrame, colours: dict[tuple[float, float], str]
) -> None:
    """The sampled (filtered) CoP: lateral y across, fore-aft x up, as the paper's Fig. 6."""
    if len(samples):
        x_d = float(samples["cop_x_desired_m"].iloc[0])
        y_d = float(samples["cop_y_desired_m"].iloc[0])
        hx, hy = STABLE_HALF_WIDTH_M["x"], STABLE_HALF_WIDTH_M["y"]
        ax.add_patch(Rectangle((y_d - hy, x_d - hx), 2 * hy, 2 * hx, color="tab:blue",
                               alpha=0.2, label="stable region (paper)"))  # fmt: skip
        ax.axvline(y_d, color="k", ls="--", lw=0.7)
        ax.axhline(x_d, color="k", ls="--", lw=0.7, label="desired CoP")
    for (fx, fy), group in samples.groupby(["fx_hz", "fy_hz"], sort=True):
        ax.scatter(group["sensors_cop_y_m"], group["sensors_cop_x_m"], s=8, alpha=0.7,
                   color=colours[fx, fy], label=_frequency_label(fx, fy))  # fmt: skip
    ax.set_xlabel(AXIS_LABELS["y"])
    ax.set_ylabel(AXIS_LABELS["x"])
    ax.set_title("sampled CoP (filtered), all seeds", fontsize=9)
    ax.xaxis.set_major_locator(MaxNLocator(5))
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2)


def _bounds_panel(
    ax: Axes,
    axis: str,
    cells: pd.DataFrame,
    colours: dict[tuple[float, float], str],
    fy: float | None,
    fall_above_hz: float | None,
) -> None:
    """Min and max of one axis of the sampled CoP against f_x."""
    df = cells.sort_values("fx_hz")
    f = df["fx_hz"].to_numpy(float)
    if len(df):
        _stable_region(ax, axis, float(df[f"cop_{axis}_desired_m"].iloc[0]), label=True)
    low = df[f"sensors_cop_{axis}_min_m"].to_numpy(float)
    high = df[f"sensors_cop_{axis}_max_m"].to_numpy(float)
    ax.fill_between(f, low, high, color="tab:red", alpha=0.15, lw=0)
    ax.plot(f, low, "-", color="tab:red", lw=1.4, label="filtered CoP: min, max")
    ax.plot(f, high, "-", color="tab:red", lw=1.4)
    ax.plot(f, df[f"plant_cop_{axis}_min_m"], "--", color="0.3", lw=1, label="true CoP: min, max")
    ax.plot(f, df[f"plant_cop_{axis}_max_m"], "--", color="0.3", lw=1)
    points = [colours[fx, fy_] for fx, fy_ in zip(df["fx_hz"], df["fy_hz"], strict=True)]
    ax.scatter(np.r_[f, f], np.r_[low, high], c=points + points, s=28, zorder=3)
    fell = df["success_rate"].to_numpy(float) < 1
    if fell.any():
        ax.plot(np.r_[f[fell], f[fell]], np.r_[low[fell], high[fell]], "x", color="k", ms=9,
                mew=1.5, zorder=4, label="a seed fell")  # fmt: skip
    if fall_above_hz is not None:
        ax.axvline(fall_above_hz, color="gold", lw=2, ls=":",
                   label=f"paper: falls above {fall_above_hz:g} Hz")  # fmt: skip
    motion = "= $f_y$" if fy is None else f"($f_y$ = {fy:g} Hz)"
    ax.set_xlabel(f"roll frequency $f_x$ (Hz) {motion}")
    ax.set_ylabel(AXIS_LABELS[axis])
    ax.set_title(f"bounds of the {'lateral' if axis == 'y' else 'fore-aft'} CoP", fontsize=9)
    ax.grid(alpha=0.3)


def scan_figure(
    samples: pd.DataFrame,
    cells: pd.DataFrame,
    path: Path,
    title: str = "",
    fy: float | None = None,
    fall_above_hz: float | None = None,
) -> Path:
    """Figs. 6-7: the sampled CoP (left) and its bounds, min/max per axis, against f_x.

    Each frequency has one colour in all three panels; frequencies where a seed fell are
    crossed. ``fall_above_hz`` marks the paper's onset of falls (Fig. 6).
    """
    fig = Figure(figsize=(15, 5.0))
    scatter, lateral, fore_aft = (fig.add_subplot(1, 3, k) for k in (1, 2, 3))
    keys = sorted(zip(cells["fx_hz"], cells["fy_hz"], strict=True))
    colours = {key: f"C{k % 10}" for k, key in enumerate(keys)}
    _samples_panel(scatter, samples, colours)
    _bounds_panel(lateral, "y", cells, colours, fy, fall_above_hz)
    _bounds_panel(fore_aft, "x", cells, colours, fy, fall_above_hz)
    fore_aft.legend(fontsize=7, loc="upper center", bbox_to_anchor=(-0.15, -0.16), ncol=3)
    fig.subplots_adjust(wspace=0.4)  # room for the y labels between the panels
    if title:
        fig.suptitle(title, fontsize=10)
    return save_png(fig, path)


def table1_figure(table: pd.DataFrame, path: Path, title: str = "") -> Path:
    """Success rate, CoP error (standing phase and time-matched) and standing time per
    controller, with the paper's values as reference lines."""
    ours = table[table["source"] == "ours"].reset_index(drop=True)
    papers = table[table["source"] == "paper"].reset_index(drop=True)
    names = list(ours["method"])
    x = np.arange(len(names))
    fig = Figure(figsize=(13, 4.6))
    rate, error, standing = (fig.add_subplot(1, 3, k) for k in (1, 2, 3))
    styles = ["-", "--", ":"]

    bars = [rate.bar(x, 100 * ours["success_rate"].astype(float), color="tab:blue", label="ours")]
    bars.append(error.bar(x - 0.2, 1000 * ours["cop_err_true_mean_m"].astype(float), width=0.4,
                          color="tab:blue", label="ours: standing phase"))  # fmt: skip
    bars.append(error.bar(x + 0.2, 1000 * ours["cop_err_true_timematched_mean_m"].astype(float),
                          width=0.4, color="tab:orange", label="ours: time-matched"))  # fmt: skip
    for k, row in papers.iterrows():
        style = styles[k % len(styles)]
        label = f"paper: {row['method']}"
        if np.isfinite(row["success_rate"]):
            rate.axhline(100 * row["success_rate"], color="tab:red", ls=style, label=label)
        if np.isfinite(row["cop_err_true_mean_m"]):
            error.axhline(1000 * row["cop_err_true_mean_m"], color="tab:red", ls=style,
                          label=label)  # fmt: skip
    bars.append(
        standing.bar(x, ours["standing_time_mean_s"].astype(float), color="tab:blue", label="ours")
    )
    if len(ours):
        standing.axhline(float(ours["duration_s"].max()), color="k", ls="--",
                         label="scenario duration")  # fmt: skip
    formats = ("%.0f %%", "%.0f", "%.0f", "%.1f s")
    for ax, container, fmt in zip((rate, error, error, standing), bars, formats, strict=True):
        ax.bar_label(container, fmt=fmt, fontsize=7, padding=2)
    for ax, label in (
        (rate, "success rate (%)"),
        (error, "mean true CoP error (mm)"),
        (standing, "mean standing time (s)"),
    ):
        # The tick labels name the controllers; an axis label would sit under the legend.
        ax.set_xticks(x, names, rotation=20 if len(names) > 3 else 0)
        ax.set_ylabel(label)
        ax.grid(axis="y", alpha=0.3)
        ax.margins(y=0.12)
        # Below the axes: the bars and the reference lines stay readable.
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22), ncol=1)
    rate.set_ylim(0, 110)
    if title:
        fig.suptitle(title, fontsize=10)
    return save_png(fig, path)
