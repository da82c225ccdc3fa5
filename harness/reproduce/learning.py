"""Learning curves over seeds (paper, Figs. 4b, 5c; ``harness reproduce fig4b`` and ``fig5``).

* **fig4b**: HGP + DQN(λ) for λ ∈ {0, 0.6, 0.8}, each over ``seeds`` training seeds; the
  mean true CoP error per episode with the band from the best to the worst seed.
* **fig5**: the hybrid (HGP + DQN(λ), λ = 0.6) against DQN(λ) alone (all 121 actions) and
  HGP only (the ``hgp`` controller, which does not learn: its curve is what the table alone
  gives, episode by episode, with the same episode seeds).

Every training run is an ordinary ``harness train dqn`` run (:func:`controller.dqn_train.
train_dqn`) in ``OUT/runs/<method>-lam<λ>-seed<N>/``; a run already there is continued, not redone,
so an interrupted figure resumes where it stopped. Runs are independent and go to
``workers`` processes. ``OUT/<figure>.csv`` holds every episode of every run
(``label, lam, use_hgp, seed, episode, return, steps, end_time_s, success,
cop_err_true_mean_m, cop_err_filtered_mean_m``), ``OUT/<figure>_tenths.csv`` per curve the
mean error of the first and the last tenth of training (:func:`tenths`), ``OUT/<figure>.png``
the curves.

The runs train the quick preset's learner on the paper's scenario of these figures, 0.0333
Hz and 20° on both axes from the first episode, without the preset's curriculum and
magnitude draw (:func:`_preset`).
"""

from __future__ import annotations

import contextlib
import json
import math
import multiprocessing as mp
import queue
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from controller.dqn_train import CURVE_COLUMNS
from harness.common.cpus import local_cpus, pin_process
from harness.common.errors import HarnessError, ParameterError
from harness.common.io import write_csv_atomic, write_json_atomic
from harness.reproduce.scales import resolve_scale
from harness.sweeps.limits import MAX_SEEDS, check_count, check_workers

# A training curve's columns (controller.dqn_train) that HGP only has too, after the run's keys.
COLUMNS = (
    "label",
    "lam",
    "use_hgp",
    "seed",
    *(c for c in CURVE_COLUMNS if c not in ("epsilon", "loss", "wall_time_s")),
)
HYBRID, DQN_ALONE, HGP_ONLY = "HGP + DQN(λ)", "DQN(λ) alone", "HGP only"
# Episodes of one learning run: 300 times the paper's 322 (each episode is up to 200 s).
MAX_EPISODES = 100_000


@dataclass(frozen=True)
class LearningScale:
    """Sizes of a learning-curve figure: a learner's run stops after ``episodes`` episodes or
    ``max_steps`` decisions, whichever comes first (None: no budget beyond the episodes), and
    its ε decays over that budget; HGP only runs ``episodes`` episodes."""

    seeds: int
    episodes: int
    episode_length_s: float
    max_steps: int | None = None


SCALES: dict[str, LearningScale] = {
    # fig4b took 39 minutes on 2 cores, fig5 11 with fig4b's λ = 0.6 runs (README): the
    # hybrid's runs hold 5000 to 10 000 decisions, DQN(λ) alone's 200 episodes about 2800.
    "quick": LearningScale(seeds=5, episodes=200, episode_length_s=30.0, max_steps=10_000),
    # The paper: 40 trials of 322 episodes of up to 20 000 steps (Fig. 4b, 5c).
    "paper": LearningScale(seeds=40, episodes=322, episode_length_s=200.0),
}
# The paper's scenario of Figs. 4b and 5c, from the first episode on (Section 4.2)
FIGURE_FREQUENCY_HZ, FIGURE_MAGNITUDE_DEG = 0.0333, 20.0


@dataclass(frozen=True)
class Run:
    """One curve of one seed: a training run, or HGP only evaluated episode by episode."""

    label: str
    lam: float
    use_hgp: bool
    learns: bool
    seed: int

    @property
    def folder(self) -> str:
        """``hgp-dqn``, ``dqn`` (DQN(λ) alone) or ``hgp-only``, then λ and seed."""
        method = "hgp-only" if not self.learns else "hgp-dqn" if self.use_hgp else "dqn"
        return f"{method}-lam{self.lam:g}-seed{self.seed}"


def _preset(run: Run, scale: LearningScale) -> Any:
    """The quick preset's learner on the paper's scenario: every episode at 0.0333 Hz and
    20° on both axes, without the preset's curriculum and magnitude draw (which would make
    the first and the last episodes' errors incomparable), ε decaying over the run's
    budget as in the preset's own run (docs/decisions.md, "Learning curves")."""
    from controller.dqn_train import make_preset

    preset = make_preset("quick", lam=run.lam, use_hgp=run.use_hgp, episodes=scale.episodes)
    # without a budget of its own, the most decisions the episodes can hold, so that ε still
    # reaches its end value by the last episode
    most = scale.episodes * math.ceil(scale.episode_length_s / preset.decision_interval - 1e-9)
    budget = min(scale.max_steps or most, most)
    return replace(
        preset,
        episode_length_s=scale.episode_length_s,
        max_steps=budget,
        fx=FIGURE_FREQUENCY_HZ,
        fy=FIGURE_FREQUENCY_HZ,
        mx=FIGURE_MAGNITUDE_DEG,
        my=FIGURE_MAGNITUDE_DEG,
        magnitude_min_deg=None,
        curriculum_episodes=0,
        dqn=replace(preset.dqn, epsilon_decay_steps=budget),
    )


def run_one(run: Run, scale: LearningScale, root: Path) -> pd.DataFrame:
    """The curve of one run (trained or continued in ``root``), in :data:`COLUMNS`."""
    out = root / "runs" / run.folder
    preset = _preset(run, scale)
    if run.learns:
        from controller.dqn_train import train_dqn

        done = out / "manifest.json"
        made = json.loads(done.read_text()) if done.is_file() else None
        if made and (made["episodes_run"] >= preset.episodes or made["steps"] >= preset.max_steps):
            curve = pd.read_csv(out / "curve.csv")
        else:
            curve = train_dqn(preset, run.seed, out, resume=(out / "checkpoint.pt").is_file()).curve
    else:
        curve = _hgp_only(preset, run.seed, out)
    curve = curve.assign(label=run.label, lam=run.lam, use_hgp=run.use_hgp, seed=run.seed)
    return curve[list(COLUMNS)]


def _hgp_only(preset: Any, seed: int, out: Path) -> pd.DataFrame:
    """The ``hgp`` controller on the training scenario, one trial per episode seed."""
    from controller.dqn_train import episode_seed
    from harness.logs.mcap_log import reward
    from harness.trials.scenario import Scenario
    from harness.trials.trial import Trial

    path = out / "curve.csv"
    if path.is_file():
        curve = pd.read_csv(path)
        if len(curve) >= preset.episodes:
            return curve.iloc[: preset.episodes]
    scenario = Scenario(
        fx=preset.fx, fy=preset.fy, mx=preset.mx, my=preset.my,
        duration=preset.episode_length_s, max_duration=preset.episode_length_s,
    )  # fmt: skip
    # HGP only is the hybrid's own table, greedy: the shipped table of the run's IK family
    trial = Trial("hgp-level" if preset.ik == 1 else "hgp")
    rows = []
    try:
        for episode in range(preset.episodes):
            result = trial.run(scenario, seed=episode_seed(seed, episode))
            s = result.summary
            r, _ = reward(result.timeseries)
            rows.append(
                {
                    "episode": episode,
                    # Rewards of arriving in each recorded state after the first, as in
                    # training (a fall's -10 is the last recorded state's).
                    "return": float(r[1:].sum()),
                    "steps": len(result.timeseries) - 1,
                    "end_time_s": s["end_time_s"],
                    "success": s["success"],
                    "cop_err_true_mean_m": s["cop_err_true_mean_m"],
                    "cop_err_filtered_mean_m": s["cop_err_filtered_mean_m"],
                }
            )
    finally:
        trial.close()
    out.mkdir(parents=True, exist_ok=True)
    curve = pd.DataFrame(rows)
    write_csv_atomic(curve, path)
    return curve


def run_figure(name: str, runs: list[Run], scale: LearningScale, out: Path, workers: int) -> Path:
    """Every run (in parallel), then ``OUT/<name>.csv`` and ``OUT/<name>.png``."""
    from harness.reports.plots import learning_curves

    out.mkdir(parents=True, exist_ok=True)
    if workers > 1 and len(runs) > 1:
        ctx = mp.get_context("spawn")
        cpus: Any = ctx.Queue()
        for cpu in local_cpus() * workers:
            cpus.put(cpu)
        with ProcessPoolExecutor(workers, ctx, initializer=_pin_worker, initargs=(cpus,)) as pool:
            parts = list(pool.map(run_one, runs, [scale] * len(runs), [out] * len(runs)))
    else:
        parts = [run_one(r, scale, out) for r in runs]
    table = pd.concat(parts, ignore_index=True)
    write_csv_atomic(table, out / f"{name}.csv")
    write_csv_atomic(tenths(table), out / f"{name}_tenths.csv")
    what = "Fig. 4b: HGP + DQN(λ) for several λ" if name == "fig4b" else "Fig. 5c: methods"
    title = (
        f"{what}; {len(set(r.seed for r in runs))} seeds, episodes of up to "
        f"{scale.episode_length_s:g} s at 0.0333 Hz, 20° on both axes"
    )
    learning_curves(table, out / f"{name}.png", "cop_err_true_mean_m",
                    "mean CoP error per episode, true (m)", title=title)  # fmt: skip
    write_json_atomic(
        {"figure": name, "scale": scale.__dict__, "runs": [r.folder for r in runs]},
        out / "manifest.json",
    )
    return out / f"{name}.csv"


def tenths(table: pd.DataFrame) -> pd.DataFrame:
    """Whether each curve learned: per curve (label), the mean true CoP error of the first
    and of the last tenth of each run's episodes (at least one episode each), averaged over
    the runs (seeds); columns ``label, runs, episodes_mean, first_tenth_err_m,
    last_tenth_err_m, last_over_first``."""
    rows = []
    for label, curve in table.groupby("label", sort=False):
        first, last, episodes = [], [], []
        for _, run in curve.groupby("seed"):
            err = run.sort_values("episode")["cop_err_true_mean_m"].to_numpy()
            k = max(1, len(err) // 10)
            first.append(err[:k].mean())
            last.append(err[-k:].mean())
            episodes.append(len(err))
        a, b = float(np.mean(first)), float(np.mean(last))
        rows.append(
            {
                "label": label,
                "runs": len(first),
                "episodes_mean": float(np.mean(episodes)),
                "first_tenth_err_m": a,
                "last_tenth_err_m": b,
                "last_over_first": b / a if a > 0 else math.nan,
            }
        )
    return pd.DataFrame(rows)


def _pin_worker(cpus: Any) -> None:
    """One CPU per worker: the plant's solver thread runs on its caller's CPU, and two
    workers that happened to start on the same CPU would share it for the whole run."""
    with contextlib.suppress(queue.Empty):
        pin_process(cpus.get(timeout=1.0))


def learning_sizes(
    scale: str, seeds: int | None = None, episodes: int | None = None
) -> LearningScale:
    """The sizes of ``scale`` (``quick`` or ``paper``) with ``seeds`` and ``episodes`` put in
    where given (checked)."""
    for name, value in (("seeds", seeds), ("episodes", episodes)):
        if value is not None and value < 1:
            raise ParameterError("{" + name + "} {value!r} must be >= 1", name, value=value)
    # Stated bounds, checked before a run list is built (``--seeds 1000000000`` would fill
    # the memory); the paper has 40 seeds of 322 episodes.
    if seeds is not None:
        check_count(seeds, "seeds", MAX_SEEDS)
    if episodes is not None:
        check_count(episodes, "episodes", MAX_EPISODES)
    return resolve_scale(scale, SCALES, seeds=seeds, episodes=episodes)


def check_run_settings(seed: int, workers: int, out: Path) -> None:
    """The first seed, the process count and the output folder, before any run starts; a
    missing or corrupt HGP table fails here too."""
    from controller.dqn_train import make_preset
    from controller.hgp import load_table, table_path
    from harness.common.outputs import check_writable

    if seed < 0:
        raise ParameterError("{seed} {value!r} must be >= 0", "seed", value=seed)
    if workers < 1:
        raise ParameterError("{workers} {value!r} must be >= 1", "workers", value=workers)
    check_workers(workers)  # each a learner in a process of this machine
    if out.exists() and not out.is_dir():
        raise ParameterError("{out} {path!r} exists and is not a folder", "out", path=str(out))
    check_writable(out, "out")
    load_table(table_path(None, make_preset("quick").ik))


def fig4b_runs(lambdas: list[float], seeds: int, seed: int = 0) -> list[Run]:
    """Fig. 4b: the hybrid for each λ, over ``seeds`` training seeds from ``seed``."""
    return [
        Run(HYBRID + f", λ = {lam:g}", lam, True, True, s)
        for lam in check_lambdas(lambdas)
        for s in range(seed, seed + seeds)
    ]


def fig5_runs(lam: float, seeds: int, seed: int = 0) -> list[Run]:
    """Fig. 5c: the hybrid, DQN(λ) alone and HGP only, over ``seeds`` seeds from ``seed``."""
    (lam,) = check_lambdas([lam])
    methods = ((HYBRID, True, True), (DQN_ALONE, False, True), (HGP_ONLY, True, False))
    return [
        Run(label, lam, use_hgp, learns, s)
        for label, use_hgp, learns in methods
        for s in range(seed, seed + seeds)
    ]


def check_lambdas(values: list[float]) -> list[float]:
    for value in values:
        if not 0.0 <= value <= 1.0:
            raise HarnessError(f"lambda = {value:g} must be within [0, 1]")
    return [float(v) for v in values]


__all__ = [
    "COLUMNS",
    "SCALES",
    "LearningScale",
    "Run",
    "check_lambdas",
    "check_run_settings",
    "fig4b_runs",
    "fig5_runs",
    "learning_sizes",
    "run_figure",
    "tenths",
]
