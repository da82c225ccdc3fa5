"""The bandwidth map (Fig. 8) of `harness bandwidth` and `harness reproduce fig8`: cells as a
heat map, the outline of the 100 % cells, the paper's 100 % boundary from its text and the
100 % outline of `ankle-pd`'s shipped map."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from matplotlib.lines import Line2D
from PIL import Image

import harness
from harness.reports import bandwidth, plots
from harness.reports.bandwidth import (
    ReferenceMap,
    ankle_pd_reference,
    cell_edges,
    draw_bandwidth_map,
    full_outline,
    outline,
)
from harness.reproduce import maps, paper
from harness.sweeps import ranges

QUICK = ranges.frequencies("0:0.27:0.03", "--fx")


def square(points):
    """A loop as a set of corners (where it starts does not matter)."""
    return {tuple(np.round(p, 9)) for p in np.asarray(points)}


def table(fxs, fys, rate, mx=20.0, my=20.0):
    """A cells table with ``rate(fx, fy)`` as the success rate."""
    rows = [
        {"fx_hz": fx, "fy_hz": fy, "mx_deg": mx, "my_deg": my, "success_rate": rate(fx, fy),
         "full": rate(fx, fy) == 1.0}
        for fx in fxs
        for fy in fys
    ]  # fmt: skip
    return pd.DataFrame(rows)


def legend_texts(fig):
    return [t.get_text() for t in fig.axes[0].get_legend().get_texts()]


def lines_like(fig, style):
    """The lines of the map's axes drawn in ``style``'s colour and width."""
    return [
        line
        for line in fig.axes[0].get_lines()
        if line.get_color() == style["color"] and line.get_linewidth() == style["lw"]
    ]


# ---- the outline of the 100 % cells --------------------------------------------------------


def test_cell_edges_lie_half_way_between_the_frequencies():
    np.testing.assert_allclose(cell_edges(np.array([0.0, 0.03, 0.06])), [-0.015, 0.015, 0.045,
                                                                          0.075])  # fmt: skip
    np.testing.assert_allclose(cell_edges(np.array([0.0, 0.1, 0.3])), [-0.05, 0.05, 0.2, 0.4])
    np.testing.assert_allclose(cell_edges(np.array([0.1])), [0.095, 0.105])


def test_outline_runs_along_the_cell_edges_of_the_full_cells():
    # An L of four cells (row j = f_y index, column i = f_x index) on edges 0..3 and 0..2.
    mask = np.array([[1, 1, 1], [1, 0, 0]], dtype=bool)
    (loop,) = outline(mask, np.array([0.0, 1.0, 2.0, 3.0]), np.array([0.0, 10.0, 20.0]))
    assert np.array_equal(loop[0], loop[-1])  # closed
    assert len(loop) == 7  # six corners, not the points where the outline runs straight on
    assert square(loop) == {(0, 0), (3, 0), (3, 10), (1, 10), (1, 20), (0, 20)}
    # Counter-clockwise: the area by the shoelace formula is the cells', 40.
    x, y = loop[:-1, 0], loop[:-1, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) == pytest.approx(40.0)


def test_cells_touching_at_a_corner_and_a_hole_are_loops_of_their_own():
    edges = np.arange(4.0)
    diagonal = outline(np.array([[1, 0], [0, 1]], dtype=bool), edges[:3], edges[:3])
    assert sorted(len(loop) for loop in diagonal) == [5, 5]
    assert {frozenset(square(loop)) for loop in diagonal} == {
        frozenset({(0, 0), (1, 0), (1, 1), (0, 1)}),
        frozenset({(1, 1), (2, 1), (2, 2), (1, 2)}),
    }
    ring = np.ones((3, 3), dtype=bool)
    ring[1, 1] = False
    loops = outline(ring, edges, edges)
    assert {frozenset(square(loop)) for loop in loops} == {
        frozenset({(0, 0), (3, 0), (3, 3), (0, 3)}),
        frozenset({(1, 1), (2, 1), (2, 2), (1, 2)}),
    }
    assert outline(np.zeros((2, 2), dtype=bool), edges[:3], edges[:3]) == []


def test_ankle_pd_outline_of_a_small_map_is_the_outline_of_its_100_percent_cells():
    # Like ankle-pd's map: 100 % up to f_x 0.06 Hz where f_y <= 0.03 Hz, and up to f_y 0.06
    # Hz where f_x = 0; 50 % (not full) elsewhere but one cell that errored (no rate).
    fxs, fys = [0.0, 0.03, 0.06, 0.09], [0.0, 0.03, 0.06]

    def rate(fx, fy):
        if fx == 0.09 and fy == 0.06:
            return np.nan
        return 1.0 if (fy <= 0.03 and fx <= 0.06) or fx == 0.0 else 0.5

    cells = table(fxs, fys, rate)
    (loop,) = full_outline(cells)
    assert square(loop) == {(-0.015, -0.015), (0.075, -0.015), (0.075, 0.045), (0.015, 0.045),
                            (0.015, 0.075), (-0.015, 0.075)}  # fmt: skip
    # A cell is full only when every trial stood: the column `full` decides, not the rate.
    not_full = cells.assign(full=cells["full"] & ~((cells.fx_hz == 0.0) & (cells.fy_hz == 0.06)))
    (loop,) = full_outline(not_full)
    assert square(loop) == {(-0.015, -0.015), (0.075, -0.015), (0.075, 0.045), (-0.015, 0.045)}
    # Without the column: the success rate of 1.
    assert len(full_outline(cells.drop(columns="full"))[0]) == 7


def test_the_shipped_ankle_pd_map_is_the_quick_grid_at_20_degrees():
    reference = ankle_pd_reference()
    cells = reference.cells
    assert reference.controller == "ankle-pd"
    assert sorted(set(cells["fx_hz"])) == sorted(set(cells["fy_hz"])) == QUICK
    assert len(cells) == len(QUICK) ** 2
    assert set(cells["mx_deg"]) == set(cells["my_deg"]) == {20.0}
    assert set(cells["n_trials"]) == {2} and cells["n_error"].sum() == 0
    # Its 100 % area (the README: f_x <= 0.21 Hz and f_y <= 0.09 Hz) as cell edges.
    (loop,) = full_outline(cells)
    assert square(loop) == {(-0.015, -0.015), (0.225, -0.015), (0.225, 0.105), (-0.015, 0.105)}


def test_the_paper_boundary_is_the_points_its_text_states():
    points = paper.BANDWIDTH_FULL_BOUNDARY.points
    assert points[0] == (0.0, paper.BANDWIDTH_FY_MAX_HZ.value) == (0.0, 0.25)
    assert points[1] == (0.1, 0.009)
    assert points[-1] == (paper.BANDWIDTH_FX_MAX_HZ.value, 0.0) == (0.21, 0.0)


# ---- the figure ----------------------------------------------------------------------------


def test_map_on_the_quick_grid_has_cells_labels_and_both_overlays(tmp_path):
    cells = table(QUICK, QUICK, lambda fx, fy: 1.0 if fx + fy < 0.1 else 0.5 if fx < 0.2 else 0)
    fig = draw_bandwidth_map(cells, "ankle-pd: success rate, $m_x$ = $m_y$ = 20°, 2 seeds")
    texts = legend_texts(fig)
    assert any(t.startswith("this map: outline of its 100 % cells") for t in texts)
    assert any("paper" in t and "read from its text" in t for t in texts)
    assert any(t.startswith("ankle-pd: outline of its 100 % cells (shipped map") for t in texts)
    assert not any("not drawn" in t for t in texts)
    ax = fig.axes[0]
    # The paper's polyline, point for point.
    (curve,) = lines_like(fig, bandwidth.PAPER_STYLE)
    np.testing.assert_allclose(np.c_[curve.get_xdata(), curve.get_ydata()],
                               paper.BANDWIDTH_FULL_BOUNDARY.points)  # fmt: skip
    # ankle-pd's outline: the rectangle of its 100 % cells.
    (reference,) = (ln for ln in lines_like(fig, bandwidth.REFERENCE_STYLE) if len(ln.get_xdata()))
    assert square(np.c_[reference.get_xdata(), reference.get_ydata()]) == {
        (-0.015, -0.015), (0.225, -0.015), (0.225, 0.105), (-0.015, 0.105)
    }  # fmt: skip
    # This map's own outline: a staircase of four steps along f_x + f_y < 0.1, closed.
    (own,) = (ln for ln in lines_like(fig, bandwidth.OWN_STYLE) if len(ln.get_xdata()))
    assert square(np.c_[own.get_xdata(), own.get_ydata()]) == {
        (-0.015, -0.015), (0.105, -0.015), (0.105, 0.015), (0.075, 0.015), (0.075, 0.045),
        (0.045, 0.045), (0.045, 0.075), (0.015, 0.075), (0.015, 0.105), (-0.015, 0.105),
    }  # fmt: skip
    assert len(own.get_xdata()) == 10 + 1
    # Every one of the 100 cells has its rate written in it; the title names the controller.
    numbers = [t.get_text() for t in ax.texts]
    assert len(numbers) == 100 and set(numbers) == {"100", "50", "0"}
    assert "ankle-pd" in ax.get_title() and "20°" in ax.get_title()
    assert all(isinstance(h, Line2D) for h in ax.get_legend().legend_handles)

    path = plots.bandwidth_map(cells, tmp_path / "map.png", "ankle-pd")
    with Image.open(path) as im:
        assert im.format == "PNG" and min(im.size) > 500
    assert path.stat().st_size > 20_000


def test_reference_is_not_drawn_on_another_grid_or_magnitude_and_fine_grids_get_no_labels():
    fine = ranges.frequencies("0:0.27:0.01", "--fx")
    cells = table(fine, fine, lambda fx, fy: 1.0 if fy < 0.25 - 2.4 * fx else 0.3)
    fig = draw_bandwidth_map(cells)
    texts = legend_texts(fig)
    assert any("ankle-pd's 100 % outline not drawn" in t for t in texts)
    assert not any(len(ln.get_xdata()) for ln in lines_like(fig, bandwidth.REFERENCE_STYLE))
    assert lines_like(fig, bandwidth.PAPER_STYLE)
    assert len(fig.axes[0].texts) == 0  # 28 x 28 cells: the colour bar only
    # The quick grid at another magnitude: not drawn either, and the paper's is said to be 20°.
    other = draw_bandwidth_map(table(QUICK, QUICK, lambda fx, fy: 1.0, mx=10, my=10))
    texts = legend_texts(other)
    assert any("not drawn" in t for t in texts) and any("taken at 20°" in t for t in texts)
    # Without a reference: no entry at all; with one passed in, its outline on its grid.
    none = draw_bandwidth_map(table(QUICK, QUICK, lambda fx, fy: 0.0), reference=None)
    assert not any("ankle-pd" in t for t in legend_texts(none))
    assert any(t.startswith("this map: no cell with 100 %") for t in legend_texts(none))
    mine = ReferenceMap("hold", table([0.0, 0.1], [0.0], lambda fx, fy: 1.0), "a test map")
    fig = draw_bandwidth_map(table([0.0, 0.1], [0.0], lambda fx, fy: 0.5), reference=mine)
    assert "hold: outline of its 100 % cells (a test map)" in legend_texts(fig)


def test_both_commands_draw_their_png_with_the_same_function(tmp_path, monkeypatch):
    calls = []
    draw = plots.bandwidth_map

    def spy(cells, path, title="", *args, **kwargs):
        calls.append(path.name)
        return draw(cells, path, title, *args, **kwargs)

    monkeypatch.setattr(plots, "bandwidth_map", spy)
    options = {"controller": "hold", "seeds": [0], "duration": 0.5, "executor": "serial",
               "quiet": True}  # fmt: skip
    sweep = harness.bandwidth_sweep(
        harness.SweepOptions(**options, out=tmp_path / "bw"), fx=[0.0], fy=[0.0], mx=20, my=20
    )
    fig8 = maps.run_fig8(harness.SweepOptions(**options, out=tmp_path / "f8"), [0.0], [0.0], 20)
    assert calls == ["bandwidth.png", "fig8.png"]
    for result, name in ((sweep, "bandwidth.png"), (fig8, "fig8.png")):
        assert (result.root / name).stat().st_size > 10_000


def test_rates_are_written_so_that_only_100_percent_reads_100_and_interpolated_in_italics():
    assert [bandwidth._percent(r) for r in (0.0, 0.001, 0.5, 0.994, 0.996, 1.0)] == [
        "0", "<1", "50", "99", "99", "100"
    ]  # fmt: skip
    cells = table([0.0, 0.03], [0.0, 0.03], lambda fx, fy: 1.0 if fx == 0 else 0.25)
    cells["evaluated"] = [True, False, True, True]
    fig = draw_bandwidth_map(cells, reference=None)
    # Cells in order (f_x, f_y): (0, 0) run, (0, 0.03) interpolated, (0.03, *) run.
    written = sorted((t.get_position(), t.get_text(), t.get_style()) for t in fig.axes[0].texts)
    assert [(text, style) for _, text, style in written] == [
        ("100", "normal"), ("100", "italic"), ("25", "normal"), ("25", "normal")
    ]  # fmt: skip
    assert "rates in italics: cells interpolated, not run" in legend_texts(fig)
