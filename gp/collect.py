"""Training data for layer 1: random discrete actions on the co-simulated robot (paper 4.1).

Every episode is one closed-loop run of the real harness loop (:class:`harness.trials.trial.Trial`:
platform -> plant -> sensors -> controller through the co-simulation master) with the
data-collection controller :class:`RandomActionController` in the controller's place. An
episode ends at a fall (the plant's ``fallen`` output stops the master) or after
``episode_length_s``; then every component is reset (FMI reset) and the next episode starts
from the standing posture on the level platform, as the paper resets robot and platform.

The controller decides every ``decision_interval`` (:mod:`controller.discrete`, the same
semantics as every other discrete-action controller): it draws an action uniformly from the
121 pairs of :data:`controller.ik.ACTIONS` and repeats it for a number of decisions drawn
uniformly from ``hold_steps``. The default, (1, 1), draws a new action at every decision.
An action is the change of the ankle offset per decision, spread over the interval; the
changes accumulate and the IK maps the offset to the joint targets. A random policy
therefore random-walks the posture until the robot falls or the offset reaches its limits.

Each episode's platform motion is drawn (seeded) from the profile's ranges of frequency and
magnitude: random actions topple the robot within seconds, so one slow scenario would only
ever show the first few degrees of its tilt; a spread of frequencies and magnitudes covers
the ankle states that the controller meets later.

Tuples, from the master's recording at every decision k (the rows where the controller's
``decision`` output is set): the filtered HGP state s_k = [q_Ap, q̇_Ap, q_Ar, q̇_Ar] and the
action a_k that the controller chose from it (spread over the interval that follows), and
the CoP at the next decision k + 1 as measured (from the noisy FSR readings,
``cop_next_raw``), as filtered (``cop_next``) and as the plant's true value
(``cop_next_true``, diagnostics only), and the low-passed CoP error ē of the ``cop`` HGP
state (:mod:`gp.state`) at k and k + 1 (``cop_error_lp``, ``cop_error_lp_next``), run over
every recorded step as the controller runs it. Pairs where the CoP is undefined
(``cop_valid`` false at k or k + 1) are dropped.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Mapping
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from controller.ankle_pd import DEFAULT_GAINS
from controller.ankle_pd_discrete import DiscreteAnklePDController
from controller.discrete import DiscreteActionController, ik_family
from gp.coverage import COVERAGE, coverage_rows, coverage_summary
from gp.state import COP_TIME_CONSTANT, lowpass_cop_error
from harness.common.errors import HarnessError, ParameterError
from harness.common.io import write_json_atomic, write_npz_atomic
from harness.robot.actions import ACTION_LEVELS, ACTIONS, DECISION_INTERVAL

if TYPE_CHECKING:
    import pandas as pd

TRANSITIONS_FORMAT = "nao-harness-hgp-transitions"
STATE_COLUMNS = ("sensors.q_ap", "sensors.qd_ap", "sensors.q_ar", "sensors.qd_ar")
RECORDED = (
    *STATE_COLUMNS,
    "sensors.cop_x",
    "sensors.cop_y",
    "sensors.cop_x_raw",
    "sensors.cop_y_raw",
    "sensors.cop_valid",
    "plant.cop_x",
    "plant.cop_y",
    "plant.fallen",
    "controller.action_pitch",
    "controller.action_roll",
    "controller.decision",
)


class RandomActionController(DiscreteActionController):
    """Data collection: uniform random discrete actions, each held ``hold_steps`` decisions."""

    description = "data collection: uniform random discrete actions, each held a few decisions"

    def __init__(self, name: str = "controller", hold_steps: tuple[int, int] = (1, 1)) -> None:
        lo, hi = hold_steps
        if not (1 <= lo <= hi):
            raise HarnessError(f"hold_steps {hold_steps!r} must satisfy 1 <= lo <= hi")
        self.hold_steps = (int(lo), int(hi))
        super().__init__(name)

    def on_start(self) -> None:
        super().on_start()
        self.rng = np.random.default_rng(self.seed)
        self._repeats = 0
        self._action = 0

    def choose(self, t: float, state: np.ndarray) -> int:
        if self._repeats <= 0:
            self._action = int(self.rng.integers(len(ACTIONS)))
            lo, hi = self.hold_steps
            self._repeats = int(self.rng.integers(lo, hi + 1))
        self._repeats -= 1
        return self._action


class PerturbedAnklePDController(DiscreteAnklePDController):
    """Data collection that keeps the robot up: ``ankle-pd-discrete``, perturbed.

    At each decision it takes the stabilising baseline's action (the discrete action nearest
    ankle-pd's command, :mod:`controller.ankle_pd_discrete`); with probability ``perturb``
    it moves that action by a uniform draw of −``levels`` … +``levels`` levels on each axis
    (clipped to the 11 levels); with probability ``uniform`` it takes any of the 121 actions
    instead, so that every action has tuples to fit. The baseline keeps the robot standing
    through the platform's whole cycle, so the data show the tilts and CoP errors a balancer
    meets, and the perturbations show what the neighbouring actions do there.
    """

    description = "data collection: ankle-pd-discrete with random perturbations of its actions"

    def __init__(
        self,
        name: str = "controller",
        perturb: float = 0.5,
        levels: int = 2,
        uniform: float = 0.1,
        gains: Mapping[str, float] | None = None,
    ) -> None:
        self.perturb, self.levels, self.uniform = float(perturb), int(levels), float(uniform)
        # the baseline's gains where they differ from ankle-pd's defaults (CollectSettings)
        self.gains = dict(gains or {})
        super().__init__(name)

    def on_start(self) -> None:
        for name, value in self.gains.items():  # the gain parameters the law is built from
            self.set_value(name, value)
        super().on_start()
        self.rng = np.random.default_rng(self.seed)

    def choose(self, t: float, state: np.ndarray) -> int:
        base = super().choose(t, state)
        u = self.rng.random()
        n = len(ACTION_LEVELS)
        if u < self.uniform:
            return int(self.rng.integers(len(ACTIONS)))
        if u < self.uniform + self.perturb:
            shift = self.rng.integers(-self.levels, self.levels + 1, size=2)
            i = min(max(base // n + int(shift[0]), 0), n - 1)
            j = min(max(base % n + int(shift[1]), 0), n - 1)
            return i * n + j
        return base


POLICIES = ("random", "perturbed-ankle-pd")


@dataclass(frozen=True)
class CollectSettings:
    """How much data, from which platform motions (ranges are sampled per episode)."""

    episodes: int = 150
    episode_length_s: float = 20.0
    frequency_hz: tuple[float, float] = (0.0333, 0.25)
    magnitude_deg: tuple[float, float] = (5.0, 30.0)
    hold_steps: tuple[int, int] = (1, 1)  # decisions an action is repeated for
    decision_interval: float = DECISION_INTERVAL  # s between two decisions
    # "random": uniform random actions (the paper's 4.1); "perturbed-ankle-pd": the
    # stabilising baseline with perturbations (PerturbedAnklePDController), which stands
    policy: str = "random"
    perturb: float = 0.5  # perturbed-ankle-pd: share of decisions moved off the baseline
    perturb_levels: int = 2  # ... by up to this many action levels per axis
    uniform: float = 0.1  # perturbed-ankle-pd: share of decisions with any of the 121 actions
    # share of the episodes run with uniform random actions whatever the policy (they end in
    # a fall within about a second and give every action tuples); interleaved evenly
    random_share: float = 0.0
    # episode length drawn uniformly from [min, max] (s); None: episode_length_s
    episode_length_range_s: tuple[float, float] | None = None
    cop_time_constant: float = COP_TIME_CONSTANT  # s, the low-pass of the recorded ē
    # IK family of the collection controllers (controller.ik.IKFamily): the table models the
    # robot driven through it, so the controllers that use the table must drive it alike
    ik: int = 0
    # perturbed-ankle-pd: gains of the baseline other than ankle-pd's defaults, as (name,
    # value) pairs of controller.ankle_pd.AnklePDGains (the defaults are tuned for ik = 0)
    baseline_gains: tuple[tuple[str, float], ...] = ()

    def __post_init__(self) -> None:
        try:
            ik_family(self.ik)
        except ValueError as e:
            raise HarnessError(str(e)) from None
        known = set(asdict(DEFAULT_GAINS))
        for name, _ in self.baseline_gains:
            if name not in known:
                raise HarnessError(
                    f"baseline gain {name!r} is not an ankle-pd gain; "
                    f"known: {', '.join(sorted(known))}"
                )
        if not (math.isfinite(self.decision_interval) and self.decision_interval > 0):
            raise ParameterError(
                "{decision_interval} {value!r} must be > 0",
                "decision_interval",
                value=self.decision_interval,
            )
        if self.episodes < 1 or self.episode_length_s <= 0:
            raise HarnessError(
                f"collection needs episodes >= 1 and a positive episode length; got "
                f"{self.episodes}, {self.episode_length_s}"
            )
        for name, (lo, hi) in (("frequency", self.frequency_hz), ("magnitude", self.magnitude_deg)):
            if not (0 <= lo <= hi):
                raise HarnessError(f"{name} range ({lo}, {hi}) must satisfy 0 <= lo <= hi")
        if self.policy not in POLICIES:
            raise ParameterError(
                "{policy} {value!r} is not a collection policy; allowed: " + ", ".join(POLICIES),
                "policy",
                value=self.policy,
            )
        if not 0.0 <= self.random_share <= 1.0:
            raise HarnessError(f"random_share {self.random_share} must be a share in [0, 1]")
        shares = (self.perturb, self.uniform)
        if not all(0.0 <= x <= 1.0 for x in shares) or sum(shares) > 1.0 or self.perturb_levels < 0:
            raise HarnessError(
                f"perturb {self.perturb} and uniform {self.uniform} must be shares in [0, 1] "
                f"with a sum <= 1, and perturb_levels {self.perturb_levels} >= 0"
            )
        if not (math.isfinite(self.cop_time_constant) and self.cop_time_constant > 0):
            raise HarnessError(f"cop_time_constant {self.cop_time_constant!r} s must be > 0")
        if self.episode_length_range_s is not None:
            lo, hi = self.episode_length_range_s
            if not (0 < lo <= hi):
                raise HarnessError(f"episode length range ({lo}, {hi}) must satisfy 0 < lo <= hi")

    def random_episode(self, episode: int) -> bool:
        """Whether ``episode`` is one of the random-action share (evenly interleaved)."""
        if self.policy == "random":
            return True
        return math.floor((episode + 1) * self.random_share) > math.floor(
            episode * self.random_share
        )

    def controller(self) -> DiscreteActionController:
        """The data-collection controller of :attr:`policy`."""
        if self.policy == "random":
            return RandomActionController(name="controller", hold_steps=self.hold_steps)
        return PerturbedAnklePDController(
            name="controller", perturb=self.perturb, levels=self.perturb_levels,
            uniform=self.uniform, gains=dict(self.baseline_gains),
        )  # fmt: skip


@dataclass
class Transitions:
    """Tuples (s_k, a_k, CoP_{k+1}) and what they came from."""

    states: np.ndarray  # (n, 4) filtered q_Ap, q̇_Ap, q_Ar, q̇_Ar (rad, rad/s)
    action_index: np.ndarray  # (n,) index into controller.ik.ACTIONS
    cop_next: np.ndarray  # (n, 2) filtered CoP x, y at k + 1 (m, platform frame)
    cop_next_raw: np.ndarray  # (n, 2) measured (unfiltered) CoP at k + 1
    cop_next_true: np.ndarray  # (n, 2) the plant's true CoP at k + 1 (diagnostics)
    cop: np.ndarray  # (n, 2) filtered CoP at k
    episode: np.ndarray  # (n,) episode number
    manifest: dict[str, Any]
    wall_time_s: float = 0.0  # collection time; kept out of the manifest so that it is reproducible
    # low-passed filtered CoP error ē (gp.state) at k and k + 1 (m); None in older files
    cop_error_lp: np.ndarray | None = None
    cop_error_lp_next: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.states.shape[0])

    def target(self, source: str) -> np.ndarray:
        """The CoP(t+1) array named ``source``: ``raw``, ``filtered`` or ``true``, or the
        low-passed CoP error ē(t+1) (``lowpass``, relative to the desired CoP)."""
        arrays = {"raw": self.cop_next_raw, "filtered": self.cop_next, "true": self.cop_next_true}
        if source == "lowpass":
            return self.lowpass()[1]
        if source not in arrays:
            raise HarnessError(
                f"CoP target {source!r} is not known; use one of: {', '.join(arrays)}"
            )
        return arrays[source]

    def lowpass(self) -> tuple[np.ndarray, np.ndarray]:
        """(ē at k, ē at k + 1); a clear error for data collected before they were recorded."""
        if self.cop_error_lp is None or self.cop_error_lp_next is None:
            raise HarnessError(
                "these transitions have no low-passed CoP error (collected by an older "
                "version); collect them again for the cop HGP state"
            )
        return self.cop_error_lp, self.cop_error_lp_next

    def save(self, path: Path | str) -> Path:
        """NPZ (arrays only, no pickle) with the manifest as a JSON string inside; the
        manifest is also written next to it as ``<name>.json``."""
        path = Path(path)
        lowpass = {}
        if self.cop_error_lp is not None and self.cop_error_lp_next is not None:
            lowpass = {
                "cop_error_lp": self.cop_error_lp,
                "cop_error_lp_next": self.cop_error_lp_next,
            }
        # Written to a temporary file and renamed: never a half-written artifact.
        write_npz_atomic(
            path,
            format=np.array(TRANSITIONS_FORMAT),
            **lowpass,
            states=self.states,
            action_index=self.action_index.astype(np.int16),
            cop_next=self.cop_next,
            cop_next_raw=self.cop_next_raw,
            cop_next_true=self.cop_next_true,
            cop=self.cop,
            episode=self.episode.astype(np.int32),
            manifest=np.array(json.dumps(self.manifest, sort_keys=True)),
        )
        write_json_atomic(self.manifest, path.with_suffix(".json"))
        return path

    @classmethod
    def load(cls, path: Path | str) -> Transitions:
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                if str(data["format"]) != TRANSITIONS_FORMAT:
                    raise HarnessError(f"{str(path)!r} is not an HGP transitions file")
                arrays = {k: data[k] for k in data.files}
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise HarnessError(
                f"transitions {str(path)!r} cannot be read ({type(exc).__name__})"
            ) from None
        return cls(
            states=arrays["states"].astype(np.float64),
            action_index=arrays["action_index"].astype(np.int64),
            cop_next=arrays["cop_next"].astype(np.float64),
            cop_next_raw=arrays["cop_next_raw"].astype(np.float64),
            cop_next_true=arrays["cop_next_true"].astype(np.float64),
            cop=arrays["cop"].astype(np.float64),
            episode=arrays["episode"].astype(np.int64),
            manifest=json.loads(str(arrays["manifest"])),
            cop_error_lp=arrays["cop_error_lp"].astype(np.float64)
            if "cop_error_lp" in arrays
            else None,
            cop_error_lp_next=arrays["cop_error_lp_next"].astype(np.float64)
            if "cop_error_lp_next" in arrays
            else None,
        )


def action_indices(pitch: np.ndarray, roll: np.ndarray) -> np.ndarray:
    """Index into ``ACTIONS`` of recorded (Δq_Ap, Δq_Ar) values (nearest pair)."""
    values = np.stack([pitch, roll], axis=-1)
    d = ((values[:, None, :] - ACTIONS[None, :, :]) ** 2).sum(-1)
    index = d.argmin(-1)
    if len(values) and np.sqrt(d[np.arange(len(values)), index]).max() > 1e-9:
        raise HarnessError("recorded actions are not the discrete actions of controller.ik")
    return index


def episode_seed(seed: int, episode: int) -> int:
    """A per-episode seed (sensors noise, controller actions) derived from the run's seed."""
    return int(np.random.SeedSequence([seed, episode]).generate_state(1)[0])


def _tuples(
    frame: pd.DataFrame, desired: tuple[float, float], step: float, time_constant: float
) -> dict[str, np.ndarray]:
    """Consecutive decisions' rows -> tuples (s_k, a_k, CoP_{k+1}), with ē at k and k + 1."""
    rows = frame["controller.decision"].to_numpy().astype(bool)
    every = frame["sensors.cop_valid"].to_numpy().astype(bool)
    errors = np.stack(
        [frame["sensors.cop_x"].to_numpy(float) - desired[0],
         frame["sensors.cop_y"].to_numpy(float) - desired[1]],
        axis=-1,
    )  # fmt: skip
    e_bar = lowpass_cop_error(errors, every, step, time_constant)[rows]
    v = {c: frame[c].to_numpy()[rows] for c in RECORDED}
    valid = v["sensors.cop_valid"].astype(bool)
    keep = valid[:-1] & valid[1:]
    states = np.stack([v[c] for c in STATE_COLUMNS], axis=-1).astype(np.float64)
    actions = action_indices(v["controller.action_pitch"], v["controller.action_roll"])
    cop = np.stack([v["sensors.cop_x"], v["sensors.cop_y"]], axis=-1).astype(np.float64)
    raw = np.stack([v["sensors.cop_x_raw"], v["sensors.cop_y_raw"]], axis=-1).astype(np.float64)
    true = np.stack([v["plant.cop_x"], v["plant.cop_y"]], axis=-1).astype(np.float64)
    return {
        "states": states[:-1][keep],
        "action_index": actions[:-1][keep],
        "cop_next": cop[1:][keep],
        "cop_next_raw": raw[1:][keep],
        "cop_next_true": true[1:][keep],
        "cop": cop[:-1][keep],
        "cop_error_lp": e_bar[:-1][keep],
        "cop_error_lp_next": e_bar[1:][keep],
    }


def collect(
    settings: CollectSettings,
    seed: int,
    progress: Callable[[int, int], None] | None = None,
) -> Transitions:
    """Run ``settings.episodes`` episodes on the plant and return their tuples."""
    from harness.trials.scenario import Scenario
    from harness.trials.trial import Trial, desired_cop

    rng = np.random.default_rng(np.random.SeedSequence([seed, 0x5CE]))
    trial = Trial("hold")  # the loop of a trial; its controller is replaced below
    policy = settings.controller()
    random_policy = (
        policy
        if settings.policy == "random"
        else RandomActionController(name="controller", hold_steps=settings.hold_steps)
    )
    trial.controller_parameters = {
        "decision_interval": settings.decision_interval,
        "ik": float(settings.ik),
    }
    desired = desired_cop(trial.step)
    parts: list[dict[str, np.ndarray]] = []
    episodes: list[dict[str, Any]] = []
    coverage: list[np.ndarray] = []
    wall = time.perf_counter()
    try:
        for e in range(settings.episodes):
            fx, fy = rng.uniform(*settings.frequency_hz, size=2)
            mx, my = rng.uniform(*settings.magnitude_deg, size=2) * rng.choice([-1.0, 1.0], 2)
            # drawn after the platform so that the default settings keep their episodes
            length = settings.episode_length_s
            if settings.episode_length_range_s is not None:
                length = round(float(rng.uniform(*settings.episode_length_range_s)), 2)
            scenario = Scenario(
                fx=round(float(fx), 4),
                fy=round(float(fy), 4),
                mx=round(float(mx), 2),
                my=round(float(my), 2),
                duration=length,
            )
            ep_seed = episode_seed(seed, e)
            random_actions = settings.random_episode(e)
            trial.controller = random_policy if random_actions else policy
            master, _ = trial.build(scenario, ep_seed)
            observer = master.observe([*RECORDED, *COVERAGE])
            result = master.run()
            frame = observer.to_dataframe()
            coverage.append(coverage_rows(frame))
            for component in master.components.values():
                component.reset()
            if not result.ok:
                raise HarnessError(
                    f"data collection episode {e} failed: {result.reason}: {result.message}"
                )
            part = _tuples(frame, desired, trial.step, settings.cop_time_constant)
            part["episode"] = np.full(len(part["states"]), e, dtype=np.int64)
            parts.append(part)
            fallen = bool(frame["plant.fallen"].iloc[-1])
            episodes.append(
                {
                    "episode": e,
                    "seed": ep_seed,
                    **scenario.columns(),
                    "end_time_s": round(float(result.time), 4),
                    "fallen": fallen,
                    "tuples": len(part["states"]),
                    **({} if settings.policy == "random" else {"random_actions": random_actions}),
                }
            )
            if progress is not None:
                progress(e + 1, settings.episodes)
    finally:
        trial.close()  # ends the controller in place; the other policy, if any, here
        if random_policy is not policy:
            (random_policy if trial.controller is policy else policy).terminate()
    data = {k: np.concatenate([p[k] for p in parts]) for k in parts[0]}
    counts = np.bincount(data["action_index"], minlength=len(ACTIONS))
    covered = coverage_summary(np.concatenate(coverage), episodes, desired_cop(trial.step))
    manifest = {
        "format": TRANSITIONS_FORMAT,
        "seed": seed,
        "settings": asdict(settings),
        "control_step_s": trial.step,
        "desired_cop_m": list(desired_cop(trial.step)),
        "tuples": len(data["states"]),
        "falls": int(sum(ep["fallen"] for ep in episodes)),
        "simulated_s": covered["robot_time_s"],
        "tuples_per_action_min": int(counts.min()),
        "tuples_per_action_max": int(counts.max()),
        "coverage": covered,
        "episodes": episodes,
    }
    return Transitions(manifest=manifest, wall_time_s=time.perf_counter() - wall, **data)


__all__ = [
    "POLICIES",
    "CollectSettings",
    "PerturbedAnklePDController",
    "RandomActionController",
    "Transitions",
    "action_indices",
    "collect",
    "coverage_summary",
    "episode_seed",
]
