"""``harness train hgp``: collect data, fit the HGP, write the reduced action table.

Presets (:data:`PRESETS`), one dataclass each holding every setting of the pipeline:

* ``quick``: the ``cop`` HGP state (:mod:`gp.state`) at one decision per 0.5 s, from 500
  episodes of data that stand (perturbed ``ankle-pd-discrete``, with random-action episodes
  interleaved), at most 200 tuples per action, the expected cost over two decisions (the
  action, then no change; :mod:`gp.horizon`) in its cautious form, the no-change and
  one-level actions in every set; under ten minutes on 2 cores. Its table is the ``hgp``
  controller's default.
* ``paper-quick``: the paper's state, random actions, 0.1 s decisions, 1000 episodes (about
  7000 tuples); the table ``hgp-dqn``'s shipped weights were trained with.
* ``paper``: episodes of up to 20 000 control steps as in the paper (Section 4.1), 5000 of
  them (10× the paper's count, since here they end at a fall after about a second) and at
  most 500 tuples per action; about an hour on 2 cores, mostly simulation.

Outputs in ``--out``: ``transitions.npz`` (+ ``transitions.json``, the data manifest),
``hgp_table.npz`` (the artifact the ``hgp`` controller and DQN(λ) load) and
``manifest.json`` (preset, seed, counts, timings, versions, SHA-256 of the files). The
same preset and seed give the same data and the same table.
"""

from __future__ import annotations

import logging
import platform
import time
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import torch

from gp.collect import CollectSettings, Transitions, collect
from gp.cost import CostSettings
from gp.exact import FitSettings
from gp.hgp import HGPResult, HGPSettings, build_table
from gp.table import ReductionRule
from harness.common.bounds import check_seed
from harness.common.errors import HarnessError, ParameterError
from harness.common.io import file_sha256, write_json_atomic
from harness.robot.actions import ACTIONS, SMALL_ACTIONS

log = logging.getLogger(__name__)

TABLE_NAME = "hgp_table.npz"
DATA_NAME = "transitions.npz"


@dataclass(frozen=True)
class HGPPreset:
    """Every hyperparameter of the ``harness train hgp`` pipeline."""

    name: str
    collect: CollectSettings
    hgp: HGPSettings
    cost: CostSettings = field(default_factory=CostSettings)
    rule: ReductionRule = field(default_factory=ReductionRule)
    # Layer-1 target: the measured CoP(t+1) from the noisy FSR readings. The Kalman-filtered
    # CoP(t+1) is mostly the filter's memory of CoP(t): the one-step effect of an action on
    # it is several times smaller relative to the unexplained spread (docs/decisions.md).
    target: str = "raw"


# The level pelvis's collection baseline: ankle-pd-discrete with lower integral gains
LEVEL_BASELINE_GAINS = (("ki_pitch", 4.0), ("ki_roll", 4.0), ("kii_pitch", 1.0), ("kii_roll", 1.0))
QUICK = HGPPreset(
    name="quick",
    # Data that stand (docs/decisions.md, "Half-second decisions for the HGP"): 100
    # episodes of ankle-pd-discrete with random perturbations (40 % of decisions moved by
    # up to 2 levels, 20 % any action) and, interleaved, 400 random-action episodes so
    # that every action has tuples; platforms up to the training scenario's 20°.
    collect=CollectSettings(
        episodes=500,
        episode_length_s=20.0,
        frequency_hz=(0.0333, 0.15),
        magnitude_deg=(0.0, 20.0),
        decision_interval=0.5,
        policy="perturbed-ankle-pd",
        perturb=0.4,
        perturb_levels=2,
        uniform=0.2,
        random_share=0.8,
    ),
    # The cost over two decisions (1 s: the action, then no change; gp.horizon), 16
    # rollouts per state and action (docs/decisions.md, "The horizon").
    hgp=HGPSettings(n_max=200, n_fit=100, n_min=15, state="cop", horizon=2, rollouts=16),
    # Λ at twice the stable region's half-widths: the errors the robot shows reach tens
    # of mm (docs/decisions.md); the picks were the same at 1× and 4×. Cautious: a
    # prediction's uncertainty cannot lower its cost (gp.cost).
    cost=CostSettings(half_widths=(0.01, 0.02), uncertainty="cautious"),
    rule=ReductionRule(always=SMALL_ACTIONS),
    target="lowpass",
)


PRESETS: dict[str, HGPPreset] = {
    "quick": QUICK,
    # The level-pelvis IK family's table (IKFamily.LEVEL), the hybrid's (docs/decisions.md,
    # "The IK family of the learned controllers"): quick's model, cost and platforms; the
    # data-collection baseline drives the level pelvis with lower integral gains (ankle-pd's
    # defaults, tuned for the parallelogram at 10 ms, fall within 7 s at 20° when deciding
    # every 0.5 s through it), perturbed more gently (30 % of decisions by one level, 10 %
    # any action: quick's perturbations topple it in 86 of 100 episodes), on the slow
    # platforms it can stand (its roll bandwidth ends near 0.06 Hz).
    "quick-level": replace(
        QUICK,
        name="quick-level",
        collect=replace(
            QUICK.collect,
            frequency_hz=(0.0333, 0.06),
            perturb=0.3,
            perturb_levels=1,
            uniform=0.1,
            ik=1,
            baseline_gains=LEVEL_BASELINE_GAINS,
        ),
    ),
    "paper-quick": HGPPreset(
        name="paper-quick",
        # The paper's state and random data at the quick scale (the preset "quick" was this
        # until the cop state): the table hgp-dqn's shipped weights were trained with.
        # A random walk of 0.1 s decisions topples the robot within about 1.5 s (15 tuples):
        # 1000 episodes give every one of the 121 actions more than n_min tuples.
        collect=CollectSettings(episodes=1000, episode_length_s=20.0),
        hgp=HGPSettings(n_max=200, n_fit=100, n_min=30),
    ),
    "paper": HGPPreset(
        name="paper",
        # The paper's cap of 20 000 steps per episode; 10× its 500 episodes because random
        # actions topple this robot within about a second (the paper's episodes ran long).
        collect=CollectSettings(episodes=5000, episode_length_s=200.0),
        hgp=HGPSettings(
            n_max=500,
            n_fit=150,
            n_min=50,
            layer1_fit=FitSettings(iterations=300),
            layer2_fit_states=128,
        ),
    ),
}


def get_preset(name: str) -> HGPPreset:
    try:
        return PRESETS[name]
    except KeyError:
        raise HarnessError(
            f"unknown HGP preset {name!r}; known presets: {', '.join(PRESETS)}"
        ) from None


@dataclass
class TrainResult:
    table_path: Path
    data_path: Path
    manifest_path: Path
    manifest: dict[str, Any]
    hgp: HGPResult


@dataclass(frozen=True)
class HGPTraining:
    """One run of the HGP pipeline (``harness train hgp``): what :func:`train` takes.

    ``preset`` is a name of :data:`PRESETS`; ``decision_interval`` overrides the
    data-collection policy's seconds between two decisions where not None.
    """

    preset: str = "quick"
    seed: int = 0
    out: Path | str = Path("results/train/hgp")
    decision_interval: float | None = None

    def resolved(self) -> HGPPreset:
        """The preset (checked)."""
        return get_preset(self.preset)


def train(run: HGPTraining) -> TrainResult:
    """Collect the data, fit the HGP and write the table of ``run``; see :func:`train_hgp`."""
    return train_hgp(run.preset, run.seed, run.out, decision_interval=run.decision_interval)


def model_inputs(
    data: Transitions, preset: HGPPreset, desired: tuple[float, float]
) -> tuple[np.ndarray, np.ndarray, tuple[float, float]]:
    """The layer-1 inputs, targets and the cost's target for the preset's state space.

    ``paper``: s = [q_Ap, q̇_Ap, q_Ar, q̇_Ar], target the CoP(t+1) named by ``preset.target``,
    cost around the desired CoP. ``cop``: s = [ē_x, q_Ap, ē_y, q_Ar], target ē(t+1), cost
    around zero error (``preset.target`` must be ``lowpass``)."""
    if preset.hgp.state == "paper":
        return data.states, data.target(preset.target), desired
    if preset.target != "lowpass":
        raise HarnessError(
            f"the cop HGP state predicts the low-passed CoP error: target must be 'lowpass', "
            f"not {preset.target!r}"
        )
    e_bar, e_bar_next = data.lowpass()
    states = np.stack([e_bar[:, 0], data.states[:, 0], e_bar[:, 1], data.states[:, 2]], axis=-1)
    return states, e_bar_next, (0.0, 0.0)


def fit_from_data(
    data: Transitions, preset: HGPPreset, seed: int, target: tuple[float, float]
) -> HGPResult:
    """The model half of the pipeline: layer 1, layer 2, Eq. 9, the table."""
    provenance = {
        "preset": preset.name,
        "target": preset.target,
        "data": {k: v for k, v in data.manifest.items() if k != "episodes"},
    }
    states, next_values, cost_target = model_inputs(data, preset, target)
    made = {**asdict(preset.collect), **data.manifest.get("settings", {})}  # the data's own
    return build_table(
        states,
        data.action_index,
        next_values,
        ACTIONS,
        cost_target,
        preset.hgp,
        preset.cost,
        preset.rule,
        seed=seed,
        provenance=provenance,
        decision_interval=float(made["decision_interval"]),
        cop_time_constant=float(made["cop_time_constant"]),
        ik=int(made.get("ik", 0)),  # data collected before the setting existed: parallelogram
    )


def train_hgp(
    preset_name: str, seed: int, out: Path | str, decision_interval: float | None = None
) -> TrainResult:
    """Run the whole pipeline and write its artifacts into ``out``."""
    preset = get_preset(preset_name)
    if decision_interval is not None:
        collect_settings = replace(preset.collect, decision_interval=float(decision_interval))
        preset = replace(preset, collect=collect_settings)
    check_seed(seed)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ParameterError("{out} {path!r} exists and is not a folder", "out", path=str(out))
    out.mkdir(parents=True, exist_ok=True)
    wall = time.perf_counter()

    def progress(done: int, total: int) -> None:
        if done % max(1, total // 10) == 0 or done == total:
            log.info("collected %d/%d episodes", done, total)

    data = collect(preset.collect, seed, progress)
    data_path = data.save(out / DATA_NAME)
    log.info("%d tuples from %d episodes in %.1f s", len(data), preset.collect.episodes,
             data.wall_time_s)  # fmt: skip
    target = tuple(data.manifest["desired_cop_m"])
    result = fit_from_data(data, preset, seed, (float(target[0]), float(target[1])))
    table_path = result.table.save(out / TABLE_NAME)
    manifest = {
        "command": f"harness train hgp --preset {preset.name} --seed {seed}"
        + (f" --decision-interval {decision_interval:g}" if decision_interval is not None else ""),
        "preset": asdict(preset),
        "seed": seed,
        "tuples": len(data),
        "falls": data.manifest["falls"],
        "simulated_s": data.manifest["simulated_s"],
        "n_per_action": result.layer1.n_per_action,
        "grid_states": result.table.n_states,
        "reduced_set_size_mean": float(np.mean(result.table.sizes)),
        "timings_s": {
            "collect_s": round(data.wall_time_s, 2),
            **{k: round(v, 2) for k, v in result.timings_s.items()},
            "total_s": round(time.perf_counter() - wall, 2),
        },
        "files": {
            DATA_NAME: file_sha256(data_path),
            TABLE_NAME: file_sha256(table_path),
        },
        "versions": {
            "python": platform.python_version(),
            "torch": torch.__version__,
            "numpy": np.__version__,
        },
        "threads": torch.get_num_threads(),
    }
    manifest_path = write_json_atomic(manifest, out / "manifest.json")
    return TrainResult(table_path, data_path, manifest_path, manifest, result)


__all__ = [
    "PRESETS",
    "HGPPreset",
    "HGPTraining",
    "TrainResult",
    "fit_from_data",
    "get_preset",
    "train",
    "train_hgp",
]
