"""The pictures of a trial: trial.png from `harness evaluate` and `harness plot`, the GIF of
`harness replay`, and their bad input (one line, exit status 2, nothing written)."""

from __future__ import annotations

import io
import itertools

import numpy as np
import pandas as pd
import pytest
from cli_helpers import assert_one_line_error, run_harness
from PIL import Image

from harness.logs.mcap_log import write_trial_mcap
from harness.logs.replay import frame_indices
from harness.reports.trial_plot import draw_trial, fall

# hold falls after 4.02 s at 20° (tests/controller/test_controllers.py); 4.5 s covers the fall
FALLING = ["evaluate", "--controller", "hold", "--mx", "20", "--my", "20", "--duration", "4.5"]


@pytest.fixture(scope="module")
def fallen(tmp_path_factory):
    """A trial of `hold` that falls, with its MCAP log."""
    root = tmp_path_factory.mktemp("pictures")
    out = root / "run"
    result = run_harness(*FALLING, "--out", str(out), "--log", str(root / "trial.mcap"))
    assert result.returncode == 0, result.stderr
    return root, out


def _png(path) -> np.ndarray:
    with Image.open(path) as im:
        assert im.format == "PNG"
        return np.asarray(im.convert("RGB"))


def test_evaluate_writes_trial_png_and_plot_draws_it_again_from_the_csv(fallen):
    root, out = fallen
    image = _png(out / "trial.png")
    assert image.shape[0] > 800 and image.shape[1] > 1000
    assert image.std() > 20  # not a blank canvas
    # the same figure from the finished trial's timeseries.csv
    again = root / "again.png"
    result = run_harness("plot", str(out), "--out", str(again))
    assert result.returncode == 0, result.stderr
    assert np.array_equal(_png(again), image)


def test_the_trial_figure_marks_the_fall_on_every_panel(fallen):
    _, out = fallen
    frame = pd.read_csv(out / "timeseries.csv")
    summary = pd.read_csv(out / "summary.csv").iloc[0]
    fell = fall(frame)
    assert fell is not None
    assert fell[0] == pytest.approx(summary["fall_time_s"])
    assert fell[1] == summary["fall_cause"]
    fig = draw_trial(frame, summary.to_dict())
    panels = fig.axes
    assert len(panels) == 6
    for ax in panels:
        lines = [ln for ln in ax.get_lines() if ln.get_label() == "fall"]
        assert len(lines) == 1
        assert lines[0].get_xdata()[0] == pytest.approx(fell[0])
    assert f"fell at {fell[0]:.2f} s" in fig.texts[0].get_text()
    labels = {ax.get_ylabel() for ax in panels}
    assert labels == {
        "platform angle (deg)", "ankle offset (deg)", "action (deg per step)",
        "foot load (N)", "fore-aft CoP x (mm)", "lateral CoP y (mm)",
    }  # fmt: skip
    cop_x = next(ax for ax in panels if ax.get_ylabel().startswith("fore-aft"))
    assert {"stable region", "desired", "true", "filtered"} <= {
        t.get_text() for t in cop_x.get_legend().get_texts()
    }


def test_evaluate_no_plot_writes_no_png(tmp_path):
    out = tmp_path / "run"
    result = run_harness("evaluate", "--duration", "0.5", "--no-plot", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert sorted(p.name for p in out.iterdir()) == ["summary.csv", "timeseries.csv"]


def _gif_frames(path) -> list[np.ndarray]:
    frames = []
    with Image.open(path) as im:
        assert im.format == "GIF"
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")).astype(int))
    return frames


def _leg_centroid(image: np.ndarray) -> np.ndarray:
    """Centre (row, column) of the pixels of the right leg's red boxes."""
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    mask = (r > 150) & (g < 90) & (b < 90)
    assert mask.sum() > 200
    return np.argwhere(mask).mean(axis=0)


def test_replay_writes_a_gif_whose_frames_show_the_robot_moving(fallen):
    root, out = fallen
    gif = root / "trial.gif"
    result = run_harness("replay", str(root / "trial.mcap"), "--out", str(gif), "--fps", "4")
    assert result.returncode == 0, result.stderr
    frames = _gif_frames(gif)
    times = pd.read_csv(out / "timeseries.csv")["time_s"].to_numpy()
    # one frame every 0.25 s of the 4.02 s trial and the last step: 0, 0.25, ..., 4.0, 4.02
    expected = len(frame_indices(np.round(times * 1e9), fps=4.0, speed=1.0))
    assert len(frames) == expected == 18
    assert f"{expected} frames" in result.stdout
    # below the caption (time and angles change there anyway), consecutive frames differ
    body = [f[80:] for f in frames]
    changed = [np.abs(a - b).sum(axis=2).astype(bool).mean() for a, b in itertools.pairwise(body)]
    assert min(changed) > 0.001, changed
    # and the robot falls over: its right leg has moved across the picture by the end
    moved = np.linalg.norm(_leg_centroid(frames[-1]) - _leg_centroid(frames[0]))
    assert moved > 10, moved


def test_replay_bad_input_is_one_line_and_writes_nothing(fallen, tmp_path):
    root, out = fallen
    gif = tmp_path / "x.gif"
    assert_one_line_error(run_harness("replay", str(tmp_path / "nope.mcap"), "--out", str(gif)),
                          "nope.mcap", "is not a file")  # fmt: skip
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all" * 10)
    assert_one_line_error(run_harness("replay", str(junk), "--out", str(gif)),
                          "is not an MCAP file")  # fmt: skip
    # a log without the 3-D scene (no poses in the time series)
    frame = pd.read_csv(out / "timeseries.csv")
    plain = tmp_path / "plain.mcap"
    buffer = io.BytesIO()
    write_trial_mcap(buffer, frame[[c for c in frame if not c.startswith("pose_")]], {}, "p")
    plain.write_bytes(buffer.getvalue())
    assert_one_line_error(run_harness("replay", str(plain), "--out", str(gif)), "no /tf")
    assert_one_line_error(
        run_harness("replay", str(root / "trial.mcap"), "--out", str(tmp_path / "x.png")),
        "must end in .gif or .mp4",
    )
    assert_one_line_error(
        run_harness("replay", str(root / "trial.mcap"), "--out", str(gif), "--fps", "0"),
        "--fps = 0.0",
    )
    assert sorted(p.name for p in tmp_path.iterdir()) == ["junk.mcap", "plain.mcap"]


def test_plot_and_evaluate_log_bad_input_is_one_line_and_writes_nothing(fallen, tmp_path):
    _, out = fallen
    assert_one_line_error(run_harness("plot", str(tmp_path / "none")), "is not a folder")
    empty = tmp_path / "empty"
    empty.mkdir()
    assert_one_line_error(run_harness("plot", str(empty)), "has no timeseries.csv")
    assert_one_line_error(
        run_harness("plot", str(out), "--out", str(tmp_path / "t.jpg")), "must end in .png"
    )
    other = tmp_path / "other"
    other.mkdir()
    pd.DataFrame({"time_s": [0.0, 0.01], "x": [1, 2]}).to_csv(other / "timeseries.csv")
    assert_one_line_error(run_harness("plot", str(other)), "no column platform_roll_rad")
    assert sorted(p.name for p in other.iterdir()) == ["timeseries.csv"]
    run = tmp_path / "run"
    assert_one_line_error(
        run_harness("evaluate", "--duration", "0.5", "--out", str(run), "--log",
                    str(tmp_path / "trial.json")),
        "--log", "must end in .mcap",
    )  # fmt: skip
    assert not run.exists()


def test_replay_mp4_needs_ffmpeg_or_writes_a_video(fallen, tmp_path):
    from matplotlib.animation import FFMpegWriter

    root, _ = fallen
    mp4 = tmp_path / "trial.mp4"
    result = run_harness("replay", str(root / "trial.mcap"), "--out", str(mp4), "--fps", "2")
    if FFMpegWriter.isAvailable():
        assert result.returncode == 0, result.stderr
        assert mp4.stat().st_size > 1000
    else:
        assert_one_line_error(result, "needs ffmpeg on the PATH")
        assert not mp4.exists()
