"""The harness as a library: the verbs of the ``harness`` commands as functions.

``import harness`` is cheap; each name below is imported on first use (``harness.run_trial``).

* :func:`run_trial`: one trial (``harness evaluate``): a summary row and the time series;
* :func:`run_system`: a system file (``harness cosim``): the co-simulation and its CSV;
* :func:`bandwidth_sweep`, :func:`magnitude_sweep`, :func:`frequency_scan`: the sweeps
  (``harness bandwidth``, ``magnitude``, ``frequency-scan``), all set by one
  :class:`SweepOptions`;
* :func:`train_hgp`, :func:`train_dqn`, :func:`train_sb3`: the trainers (``harness train
  hgp|dqn|sb3``), each set by one frozen dataclass (:class:`HGPTraining`,
  :class:`DQNTraining`, :class:`SB3Training`: preset, seed, output folder, overrides).

A bad argument raises :class:`HarnessError` (a :class:`ParameterError` names the parameter);
the message is one line.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, TypedDict, TypeVar, Unpack

from harness.common.errors import HarnessError, ParameterError
from harness.sweeps.orchestrate import SweepOptions, SweepResult, frequency_scan
from harness.sweeps.orchestrate import bandwidth as bandwidth_sweep
from harness.sweeps.orchestrate import magnitude as magnitude_sweep
from harness.trials.scenario import Scenario

if TYPE_CHECKING:  # the trainers import torch: only when one runs
    import pandas as pd

    from controller.dqn_train import DQNTraining, TrainResult
    from controller.sb3_train import SB3Result, SB3Training
    from gp.train import HGPTraining
    from gp.train import TrainResult as HGPResult
    from harness.trials.trial import TrialResult

Progress = Callable[[int, int], None]
_Settings = TypeVar("_Settings")


class ScenarioFields(TypedDict, total=False):
    """The fields of a :class:`Scenario`, given to :func:`run_trial` as keywords."""

    fx: float
    fy: float
    mx: float
    my: float
    profile: str | None
    duration: float | None
    max_duration: float


# ---- one trial ------------------------------------------------------------------------------
def run_trial(
    controller: str = "hold",
    scenario: Scenario | None = None,
    seed: int = 0,
    *,
    decision_interval: float | None = None,
    **platform: Unpack[ScenarioFields],
) -> TrialResult:
    """Run one trial of ``controller`` (a registered name or an FMU path) on ``scenario``.

    Instead of a :class:`Scenario`, give its fields (``fx``, ``fy`` in Hz, ``mx``, ``my`` in
    deg, ``duration`` in s, ``profile``). ``decision_interval`` (s) sets the decision period
    of a discrete-action controller. The result has ``summary`` (the row of summary.csv, a
    dict) and ``timeseries`` (a DataFrame, one row per control step).
    """
    from harness.trials.trial import check_controller, with_parameters
    from harness.trials.trial import run_trial as run

    if scenario is None:
        try:
            scenario = Scenario(**platform)
        except TypeError as exc:  # a field Scenario does not have
            raise HarnessError(f"Scenario: {exc}") from None
    elif platform:
        raise HarnessError(f"give scenario or its fields ({', '.join(sorted(platform))}), not both")
    if decision_interval is not None:
        from harness.sweeps.ranges import positive

        positive(float(decision_interval), "decision_interval")
    controller = with_parameters(controller, decision_interval=decision_interval)
    check_controller(controller)  # a value its start would refuse: an error, not a result
    return run(controller, scenario, seed=seed)


# ---- a system file --------------------------------------------------------------------------
@dataclass
class SystemResult:
    """A finished co-simulation of a system file: how it ended and what it wrote.

    ``ok`` is False if a component failed or the master stopped on an error (``status``,
    ``message``); ``reason`` says why the run ended at ``time`` (s) after ``steps`` steps;
    ``csv`` is the file written and ``timeseries`` its contents (``time`` and one column per
    output variable).
    """

    ok: bool
    status: str
    reason: str
    message: str
    time: float
    steps: int
    csv: Path
    timeseries: pd.DataFrame


def run_system(system: str | Path, out: str | Path, force: bool = False) -> SystemResult:
    """Run the co-simulation described by the system file ``system`` (TOML) into ``out``.

    ``out`` (a CSV file) is replaced only with ``force``.
    """
    import pandas as pd

    from controller.registry import load_class
    from harness.common.outputs import check_new_file
    from harness.cosim.system import run_system as run

    system, out = Path(system), Path(out)
    if system.is_dir():
        raise ParameterError("{system} {path!r} is a folder; give a system file (TOML)",
                             "system", path=str(system))  # fmt: skip
    if not system.is_file():
        raise ParameterError("{system} {path!r}: no such file; give a system file (TOML)",
                             "system", path=str(system))  # fmt: skip
    if out.exists() and not out.is_dir() and not force:
        raise ParameterError("{out} {path!r} exists; give {force}=True to replace it",
                             "out", "force", path=str(out))  # fmt: skip
    check_new_file(out, "out", True)
    result, written = run(system, out, resolve=load_class)  # registered controller names
    return SystemResult(
        ok=bool(result.ok),
        status=result.status.name.lower(),
        reason=result.reason,
        message=result.message,
        time=result.time,
        steps=result.steps,
        csv=Path(written),
        timeseries=pd.read_csv(written),
    )


# ---- training -------------------------------------------------------------------------------
def train_hgp(run: HGPTraining | None = None, **fields: object) -> HGPResult:
    """Collect random-action data, fit the HGP and write its reduced action table.

    Give an :class:`HGPTraining` or its fields (``preset``, ``seed``, ``out``, ...).
    """
    from gp.train import HGPTraining, train

    return train(_settings(HGPTraining, run, fields))


def train_dqn(
    run: DQNTraining | None = None, progress: Progress | None = None, **fields: object
) -> TrainResult:
    """Train DQN(λ) (with the HGP's reduced action sets unless ``use_hgp=False``).

    Give a :class:`DQNTraining` or its fields (``preset``, ``seed``, ``out``, ``episodes``,
    ...); ``progress(done, total)`` is called after each episode.
    """
    from controller.dqn_train import DQNTraining, train

    return train(_settings(DQNTraining, run, fields), progress)


def train_sb3(
    run: SB3Training | None = None, progress: Progress | None = None, **fields: object
) -> SB3Result:
    """Train a Stable-Baselines3 agent (``algo``: sac, ppo or dqn) on PlatformBalance-v0.

    Give an :class:`SB3Training` or its fields (``algo``, ``preset``, ``seed``, ``out``,
    ``timesteps``, ...); ``progress(done, total)`` is called with the decisions made.
    """
    from controller.sb3_train import SB3Training, train

    return train(_settings(SB3Training, run, fields), progress)


def _settings(
    kind: type[_Settings], run: _Settings | None, fields: Mapping[str, object]
) -> _Settings:
    if run is None:
        try:
            return kind(**fields)
        except TypeError as exc:
            raise HarnessError(f"{kind.__name__}: {exc}") from None
    if fields:
        raise HarnessError(f"give a {kind.__name__} or its fields, not both")
    if not isinstance(run, kind):
        raise HarnessError(f"run = {run!r} is not a {kind.__name__}")
    return run


__all__ = [
    "SweepOptions",
    "SweepResult",
    "SystemResult",
    "bandwidth_sweep",
    "frequency_scan",
    "magnitude_sweep",
    "run_system",
    "run_trial",
    "train_dqn",
    "train_hgp",
    "train_sb3",
]
