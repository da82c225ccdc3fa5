"""The DQN(λ) training presets (``harness train dqn --preset``): what a run trains on and
with which hyperparameters, in one place; :func:`make_preset` puts a command's overrides in."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

from controller.discrete import DECISION_INTERVAL
from controller.dqn_lambda import DQNConfig
from controller.ik import IKFamily
from harness.common.bounds import MAX_DECISIONS, MAX_EPISODES, check_count
from harness.common.errors import HarnessError, ParameterError


@dataclass(frozen=True)
class DQNPreset:
    """The training run: how many episodes of which scenario, and DQN(λ)'s settings."""

    name: str
    episodes: int
    episode_length_s: float
    max_steps: int  # a budget of decisions over the whole run (the run stops there)
    decision_interval: float = DECISION_INTERVAL  # s between two of the learner's decisions
    fx: float = 0.0333
    fy: float = 0.0333
    mx: float = 20.0
    my: float = 20.0
    # With a value, each episode draws its roll and pitch magnitudes independently and
    # uniformly from [magnitude_min_deg, mx] and [magnitude_min_deg, my] (episode_options);
    # None: every episode has mx and my
    magnitude_min_deg: float | None = None
    # With a value, each episode also draws its roll and pitch frequencies independently and
    # uniformly from [0, frequency_max_hz] (episode_options); None: every episode has fx, fy
    frequency_max_hz: float | None = None
    checkpoint_every: int = 10
    # The magnitudes grow linearly from curriculum_start times (mx, my) at the first episode
    # to their full value after curriculum_episodes (PlatformBalanceEnv); 0: full at once.
    curriculum_episodes: int = 0
    curriculum_start: float = 1.0
    # IK family the learner's actions drive (controller.ik.IKFamily); with an HGP table it
    # must be the table's, since the table models the robot driven through one family
    ik: int = 0
    dqn: DQNConfig = field(default_factory=DQNConfig)

    def __post_init__(self) -> None:
        low = self.magnitude_min_deg
        if low is not None and not (math.isfinite(low) and 0.0 <= low <= min(self.mx, self.my)):
            raise HarnessError(
                f"magnitude_min_deg = {low!r} must be within [0, {min(self.mx, self.my):g}] "
                "(the smaller of mx and my)"
            )

    def magnitudes(self) -> str:
        """The training magnitudes in words: ``20°`` or ``20–30°`` per axis."""
        low = self.magnitude_min_deg
        return "/".join(
            f"{m:g}°" if low is None or low == m else f"{low:g}–{m:g}°" for m in (self.mx, self.my)
        )


PRESETS: dict[str, DQNPreset] = {
    # One decision per 0.5 s, the shipped HGP table's (hgp-dqn chooses within its sets), up
    # to 1500 episodes of at most one platform period (30 s) and 30 000 decisions in all.
    # Every episode draws its roll and pitch magnitudes from [20°, 30°], so that one network
    # balances at both of Table 1's rows, and the curriculum scales them from a quarter to
    # their full value over the first 60 episodes. The learner sees ē and its previous action
    # besides S, its reward measures the CoP error in cm, and it explores at ε 0.3 → 0.05
    # inside the sets (docs/decisions.md, "DQN(λ) that balances" and "Training magnitudes").
    # Its actions drive the level pelvis (ik = 1) and the hybrid chooses within the sets of
    # that family's table, hgp_table_level.npz (docs/decisions.md, "The IK family of the
    # learned controllers": 10.9 mm of CoP error at 20° against 25.2 mm with the parallelogram).
    "quick": DQNPreset(
        name="quick",
        episodes=1500,
        episode_length_s=30.0,
        max_steps=30_000,
        decision_interval=0.5,
        mx=30.0,
        my=30.0,
        magnitude_min_deg=20.0,
        checkpoint_every=50,
        curriculum_episodes=60,
        curriculum_start=0.25,
        ik=1,
        dqn=DQNConfig(
            gamma=0.95,
            cop_unit=0.01,
            inputs=("state", "cop_lowpass", "previous_action"),
            epsilon_start=0.3,
            epsilon_end=0.05,
            epsilon_decay_steps=30_000,
            refresh_every=1_000,
        ),
    ),
    # The paper's Fig. 4: 322 episodes of up to 20 000 steps.
    "paper": DQNPreset(
        name="paper",
        episodes=322,
        episode_length_s=200.0,
        max_steps=322 * 20_000,
        checkpoint_every=5,
        dqn=DQNConfig(epsilon_decay_steps=1_000_000),
    ),
}


def get_preset(name: str) -> DQNPreset:
    try:
        return PRESETS[name]
    except KeyError:
        raise HarnessError(
            f"unknown DQN preset {name!r}; known presets: {', '.join(PRESETS)}"
        ) from None


def make_preset(
    name: str | DQNPreset,
    lam: float | None = None,
    use_hgp: bool = True,
    episodes: int | None = None,
    max_steps: int | None = None,
    decision_interval: float | None = None,
    inputs: tuple[str, ...] | None = None,
    ik: int | None = None,
) -> DQNPreset:
    """A named preset with overrides (checked): λ, HGP or not, episodes, decision budget,
    decision interval, the network's inputs, the IK family."""
    preset = name if isinstance(name, DQNPreset) else get_preset(name)
    if ik is not None:
        families = [int(f) for f in IKFamily]
        if ik not in families:
            raise ParameterError(
                "{ik} {value!r} is not an IK family; allowed: {allowed}",
                "ik",
                value=ik,
                allowed=", ".join(map(str, families)),
            )
        preset = replace(preset, ik=int(ik))
    if decision_interval is not None:
        if not (math.isfinite(decision_interval) and decision_interval > 0.0):
            raise ParameterError(
                "{decision_interval} {value!r} must be > 0",
                "decision_interval",
                value=decision_interval,
            )
        preset = replace(preset, decision_interval=float(decision_interval))
    dqn = replace(preset.dqn, use_hgp=use_hgp, lam=preset.dqn.lam if lam is None else lam)
    if inputs is not None:
        dqn = replace(dqn, inputs=tuple(inputs))
    for name, value, top in (
        ("episodes", episodes, MAX_EPISODES),
        ("max_steps", max_steps, MAX_DECISIONS),
    ):
        if value is not None:
            check_count(value, name, top)
    if episodes is not None:
        preset = replace(preset, episodes=episodes)
    if max_steps is not None:
        preset = replace(preset, max_steps=max_steps)
    return replace(preset, dqn=dqn)


__all__ = ["PRESETS", "DQNPreset", "get_preset", "make_preset"]
