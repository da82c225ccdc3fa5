"""Controllers that act with a saved Stable-Baselines3 model (``harness train sb3``).

* ``sb3:DIR/model.zip``: any model that ``harness train sb3`` wrote (its ``env.json``
  beside it says the algorithm, the action space and the observation);
* ``sb3-sac``, ``sb3-ppo``: the small models shipped in ``controller/pretrained/``
  (``controller/pretrained/README.md`` says how they were made).

At each decision (:mod:`controller.discrete`) the model's deterministic action on the
observation the environment gave it in training (the filtered state S, or
:func:`harness.trials.envs.scale_state` of it) is turned into the change per decision exactly as
the environment does, so a model acts here as it did there. Loading uses SB3's own
``load``: a model file is trusted code (a pickle), as any SB3 model is; load only models
you made or trust.
"""

from __future__ import annotations

from collections.abc import Mapping
from functools import cache
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from controller.discrete import DiscreteActionController
from controller.hgp import check_made_with
from controller.ik import ACTION_LIMIT, ACTIONS
from harness.common.errors import HarnessError
from harness.cosim.component import Value

PRETRAINED = Path(__file__).resolve().parent / "pretrained"
PREFIX = "sb3:"


@cache
def _load(path: str) -> tuple[Any, dict[str, Any]]:
    """The model and its env.json, once per process and file."""
    from controller.sb3_train import _algorithm, read_env_file

    model_path = Path(path)
    if not model_path.is_file():
        raise HarnessError(
            f"no SB3 model at {path!r}; make one with `harness train sb3 --algo sac --out DIR`"
        )
    settings = read_env_file(model_path)
    import torch

    threads = torch.get_num_threads()
    try:
        model = _algorithm(settings["algo"]).load(model_path, device="cpu")
    except Exception as exc:
        raise HarnessError(
            f"{path!r} is not a readable {settings['algo'].upper()} model ({type(exc).__name__})"
        ) from None
    finally:
        torch.set_num_threads(threads)
    return model, settings


class SB3Controller(DiscreteActionController):
    """Acts with the SB3 model of :attr:`model_file` (``sb3:PATH`` sets it)."""

    description: ClassVar[str] = "a Stable-Baselines3 model: sb3:DIR/model.zip"
    model_file: ClassVar[str] = ""

    def __init__(self, name: str = "controller") -> None:
        super().__init__(name)
        if not self.model_file:
            raise HarnessError("the sb3 controller needs a model: --controller sb3:DIR/model.zip")
        self.model, self.settings = _load(str(self.model_file))
        self._scaled = self.settings.get("observation") == "scaled"
        self._discrete = self.settings.get("action_space") == "discrete"

    def check_parameters(self, values: Mapping[str, Value], step: float | None) -> None:
        """The discrete-action checks, and the model's decision interval (and IK family
        where its env.json records one): refused before a run, as ``on_start`` refuses them."""
        super().check_parameters(values, step)
        interval = float(self.parameter("decision_interval", values))
        self._check_made_with(interval, int(self.parameter("ik", values)))

    def on_start(self) -> None:
        super().on_start()
        self._check_made_with(self.decision_interval, int(self.family))

    def _check_made_with(self, interval: float, ik: int) -> None:
        # The agent learned what one decision of its interval does; another interval (or IK
        # family) is a robot it never saw. env.json records the interval; an IK family only
        # if it holds one (none does yet: the family is then not checked).
        made = self.settings.get("decision_interval")
        if made is not None:
            check_made_with(
                f"the SB3 model {str(self.model_file)!r}",
                interval, float(made), ik, int(self.settings.get("ik", ik)),
            )  # fmt: skip

    def change(self, t: float, state: np.ndarray) -> np.ndarray:
        from harness.trials.envs import scale_state

        obs = scale_state(state, self.cop_desired) if self._scaled else state.astype(np.float32)
        action, _ = self.model.predict(obs, deterministic=True)
        if self._discrete:
            return ACTIONS[int(action)]
        return np.clip(np.asarray(action, dtype=np.float64).reshape(2), -1.0, 1.0) * ACTION_LIMIT


class SB3SACController(SB3Controller):
    description: ClassVar[str] = "SB3 SAC, shipped small model (Box action, quick profile)"
    model_file: ClassVar[str] = str(PRETRAINED / "sb3_sac" / "model.zip")


class SB3PPOController(SB3Controller):
    description: ClassVar[str] = "SB3 PPO, shipped small model (Box action, quick profile)"
    model_file: ClassVar[str] = str(PRETRAINED / "sb3_ppo" / "model.zip")


@cache
def model_class(path: str) -> type[SB3Controller]:
    """The controller class of ``sb3:PATH`` (one per path, so a sweep's workers agree)."""
    if not path:
        raise HarnessError("controller 'sb3:' needs a model path: sb3:DIR/model.zip")
    return type("SB3ModelController", (SB3Controller,), {"model_file": path})


__all__ = ["PREFIX", "SB3Controller", "SB3PPOController", "SB3SACController", "model_class"]
