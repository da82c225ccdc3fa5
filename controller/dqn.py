"""``hgp-dqn`` (the paper's hybrid) and ``dqn`` (DQN(λ) alone): greedy on a trained Q-network.

At each decision (every ``decision_interval``, :mod:`controller.discrete`) the controller
evaluates Q(X, ·) on what the agent saw in training, X = [S, ē, a_prev]
(:data:`controller.dqn_observation.OBSERVATION`: the filtered 6-D state S, the low-passed CoP
error kept every step, the previous action), and takes the action of largest value among
the allowed ones: for ``hgp-dqn`` the HGP's reduced set of the nearest grid state
(:mod:`gp.table`), for ``dqn`` all 121 actions. Nothing is learned while it runs; ``harness
train dqn`` makes the weights. Its ``decision_interval`` and ``ik`` (IK family) default to
the shipped weights' (0.5 s, 1: the level pelvis) and must be the ones its weights were
trained with.

Which weights: the ``weights`` argument, else the file named by the environment variable
(``NAO_HARNESS_HGP_DQN_WEIGHTS`` / ``NAO_HARNESS_DQN_WEIGHTS``), else the pretrained file in
``controller/pretrained/`` (see ``controller/pretrained/README.md`` for how it was made).
``hgp-dqn`` finds its table as the ``hgp`` controller does (argument, then
``NAO_HARNESS_HGP_TABLE``), else the shipped table of its weights' IK family
(``pretrained/hgp_table_level.npz`` for the level pelvis, ``hgp_table.npz`` for the
parallelogram), and refuses a table other than the one it was trained with (the weights
record its SHA-256).

Weights are read with ``torch.load(weights_only=True)``: a file cannot run code on loading.
"""

from __future__ import annotations

import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch

from controller.discrete import DECISION_INTERVAL, DiscreteActionController
from controller.dqn_lambda import ActionSets, DQNConfig, QNetwork, greedy_action
from controller.dqn_observation import ObservationTracker
from controller.dqn_train import WEIGHTS_FORMAT, WEIGHTS_VERSION
from controller.hgp import HGP_DECISION_INTERVAL, check_made_with, with_defaults
from harness.common.errors import HarnessError
from harness.common.io import file_sha256
from harness.cosim.component import Value

PRETRAINED = Path(__file__).resolve().parent / "pretrained"
# The IK family of the shipped weights (both drive the level pelvis: docs/decisions.md, "The
# IK family of the learned controllers"); the parameter ``ik`` defaults to it.
SHIPPED_IK = 1


def load_weights(path: Path) -> dict[str, Any]:
    """The payload of a weights file, checked; a clear HarnessError for anything wrong."""
    if not path.is_file():
        raise HarnessError(
            f"no DQN(λ) weights at {str(path)!r}; make them with `harness train dqn --out DIR`"
        )
    try:
        payload = torch.load(path, weights_only=True, map_location="cpu")
    except Exception as exc:
        raise HarnessError(
            f"weights {str(path)!r} are not a readable torch file ({type(exc).__name__})"
        ) from None
    if not isinstance(payload, dict) or payload.get("format") != WEIGHTS_FORMAT:
        raise HarnessError(f"{str(path)!r} is not a DQN(λ) weights file")
    if payload.get("version") != WEIGHTS_VERSION:
        raise HarnessError(
            f"weights {str(path)!r} have version {payload.get('version')!r}; "
            f"this harness reads version {WEIGHTS_VERSION}"
        )
    return payload


def build_network(payload: Mapping[str, Any], path: Path) -> tuple[QNetwork, DQNConfig]:
    """The Q-network of a weights payload; refuses weights of another shape."""
    try:
        raw = json.loads(payload["config"])
        raw["hidden"] = tuple(raw["hidden"])
        config = DQNConfig(**raw)
        cop = tuple(float(v) for v in payload["cop_desired"])
    except (KeyError, TypeError, ValueError, json.JSONDecodeError) as exc:
        raise HarnessError(
            f"weights {str(path)!r}: configuration unreadable ({type(exc).__name__})"
        ) from None
    q = QNetwork(config.hidden, (cop[0], cop[1]), config.q_scale, config.inputs)
    try:
        q.load_state_dict(payload["q"])
    except (RuntimeError, KeyError, TypeError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise HarnessError(
            f"weights {str(path)!r} do not match the network {config.hidden}: {first}"
        ) from None
    q.eval()
    return q, config


def trained_with(payload: Mapping[str, Any]) -> tuple[float, int]:
    """The decision interval (s) and IK family the weights were trained with (their
    provenance's preset; weights from before a setting existed: its old value)."""
    try:
        preset = json.loads(payload["provenance"]).get("preset", {})
        return float(preset.get("decision_interval", DECISION_INTERVAL)), int(preset.get("ik", 0))
    except (KeyError, TypeError, ValueError, AttributeError, json.JSONDecodeError):
        return DECISION_INTERVAL, 0


class _GreedyQController(DiscreteActionController):
    """Greedy on Q within the allowed set; subclasses say which set and which weights."""

    use_hgp: ClassVar[bool] = True
    weights_env: ClassVar[str] = ""
    default_weights: ClassVar[str] = ""
    ports: ClassVar = with_defaults(
        DiscreteActionController.ports, HGP_DECISION_INTERVAL, SHIPPED_IK
    )

    def __init__(
        self,
        name: str = "controller",
        weights: str | Path | None = None,
        table: str | Path | None = None,
    ) -> None:
        super().__init__(name)
        env = os.environ.get(self.weights_env)
        self.weights_file = Path(weights or env or PRETRAINED / self.default_weights)
        payload = load_weights(self.weights_file)
        self.q, self.config = build_network(payload, self.weights_file)
        if self.config.use_hgp != self.use_hgp:
            kind = "HGP + DQN(λ)" if self.config.use_hgp else "DQN(λ) alone (--no-hgp)"
            raise HarnessError(f"weights {str(self.weights_file)!r} were trained as {kind}")
        self.trained_interval, self.trained_ik = trained_with(payload)
        hgp_table = None
        if self.use_hgp:
            from controller.hgp import load_table, table_path

            path = table_path(table, self.trained_ik)  # default: the weights' family's
            hgp_table = load_table(path)
            if payload.get("table_sha256") and file_sha256(path) != payload["table_sha256"]:
                raise HarnessError(
                    f"HGP table {str(path)!r} is not the one the weights "
                    f"{str(self.weights_file)!r} were trained with"
                )
        self.sets = ActionSets(hgp_table, self.config.neighbourhood)
        self.tracker = ObservationTracker()

    def on_start(self) -> None:
        super().on_start()
        check_made_with(
            f"the weights file {str(self.weights_file)!r}",
            self.decision_interval, self.trained_interval, self.family, self.trained_ik,
        )  # fmt: skip
        self.tracker.reset()
        self._desired = self.cop_desired  # a parameter: fixed for the trial

    def check_parameters(self, values: Mapping[str, Value], step: float | None) -> None:
        """The discrete-action checks, and the weights' decision interval and IK family:
        refused before a run, as ``on_start`` would refuse them."""
        super().check_parameters(values, step)
        check_made_with(
            f"the weights file {str(self.weights_file)!r}",
            float(self.parameter("decision_interval", values)), self.trained_interval,
            int(self.parameter("ik", values)), self.trained_ik,
        )  # fmt: skip

    def control(self, t: float, state: np.ndarray) -> Mapping[str, float]:
        self.tracker.advance(state, self.cop_valid, self._desired, self.step)
        return super().control(t, state)

    def decide(self, x: np.ndarray) -> int:
        """The greedy action index for X (what one decision costs, benchmarked)."""
        return greedy_action(self.q, self.sets, x, self.sets.index(x))

    def choose(self, t: float, state: np.ndarray) -> int:
        action = self.decide(self.tracker.observe(state))
        self.tracker.taken(action)
        return action


class HGPDQNController(_GreedyQController):
    description: ClassVar[str] = (
        "HGP + DQN(λ) (the paper's hybrid): greedy Q within the HGP's reduced action set"
    )
    use_hgp = True
    weights_env = "NAO_HARNESS_HGP_DQN_WEIGHTS"
    default_weights = "hgp_dqn.pt"


class DQNController(_GreedyQController):
    description: ClassVar[str] = "DQN(λ) alone: greedy Q over all 121 actions"
    use_hgp = False
    weights_env = "NAO_HARNESS_DQN_WEIGHTS"
    default_weights = "dqn.pt"


__all__ = ["DQNController", "HGPDQNController", "build_network", "load_weights"]
