"""Co-simulation harness for NAO balance controllers on an oscillating platform.

The package root is the library's front door (see the README's "Python API")::

    import harness

    result = harness.run_trial("ankle-pd", fx=0.05, fy=0.05, mx=10, my=10, duration=2)
    result.summary["success"], result.timeseries

Every name below is imported on first use, so ``import harness`` stays cheap.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING

__version__ = "0.1.0"

# name -> the module that defines it
_EXPORTS = {
    "run_trial": "harness.api",
    "run_system": "harness.api",
    "bandwidth_sweep": "harness.api",
    "magnitude_sweep": "harness.api",
    "frequency_scan": "harness.api",
    "train_hgp": "harness.api",
    "train_dqn": "harness.api",
    "train_sb3": "harness.api",
    "SystemResult": "harness.api",
    "Scenario": "harness.trials.scenario",
    "TrialResult": "harness.trials.trial",
    "SweepOptions": "harness.sweeps.orchestrate",
    "SweepResult": "harness.sweeps.orchestrate",
    "HGPTraining": "gp.train",
    "DQNTraining": "controller.dqn_train",
    "SB3Training": "controller.sb3_train",
    "HarnessError": "harness.common.errors",
    "ParameterError": "harness.common.errors",
}

if TYPE_CHECKING:
    from controller.dqn_train import DQNTraining
    from controller.sb3_train import SB3Training
    from gp.train import HGPTraining
    from harness.api import (
        SystemResult,
        bandwidth_sweep,
        frequency_scan,
        magnitude_sweep,
        run_system,
        run_trial,
        train_dqn,
        train_hgp,
        train_sb3,
    )
    from harness.common.errors import HarnessError, ParameterError
    from harness.sweeps.orchestrate import SweepOptions, SweepResult
    from harness.trials.scenario import Scenario
    from harness.trials.trial import TrialResult


def __getattr__(name: str) -> object:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'harness' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # the next access is a plain lookup
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


__all__ = [
    "DQNTraining",
    "HGPTraining",
    "HarnessError",
    "ParameterError",
    "SB3Training",
    "Scenario",
    "SweepOptions",
    "SweepResult",
    "SystemResult",
    "TrialResult",
    "bandwidth_sweep",
    "frequency_scan",
    "magnitude_sweep",
    "run_system",
    "run_trial",
    "train_dqn",
    "train_hgp",
    "train_sb3",
]
