"""The sizes of an experiment (``quick`` or ``paper``) and where its results go by default.

Every experiment of ``harness reproduce`` has presets (a dataclass per scale: grids, seeds,
episodes); :func:`resolve_scale` picks one and applies what the user gave.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import TypeVar

from harness.common.errors import ParameterError

SCALES = ("quick", "paper")
RESULTS = Path("results/reproduce")

Preset = TypeVar("Preset")


def resolve_scale(scale: str, presets: Mapping[str, Preset], **overrides: object) -> Preset:
    """The preset (a dataclass) of ``scale``, with every override that is not None applied.

    Options that refine a preset default to None on the command line, so that a value the
    user gives wins and everything else comes from the scale.
    """
    if scale not in presets:
        raise ParameterError(
            "{scale} {value!r} is not one of: {allowed}",
            "scale",
            value=scale,
            allowed=", ".join(presets),
        )
    given = {name: value for name, value in overrides.items() if value is not None}
    return dataclasses.replace(presets[scale], **given)  # type: ignore[type-var]


def default_out(name: str) -> Path:
    """The folder an experiment writes into unless told otherwise."""
    return RESULTS / name
