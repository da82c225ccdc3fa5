"""Import Exudyn for the plant, without console output.

Exudyn chooses between its two compiled modules at the first ``import exudyn``: the fast one
(no range checks, AVX2) when ``sys.exudynFast`` is true or ``EXUDYN_MODULE=fast`` is set,
else the regular one. The plant uses the regular one, which turns an indexing error into a
Python exception instead of a crash, at no measurable cost (docs/model.md, "Numerical
settings and why"). A user's choice is honoured; the fast module's import message is swallowed.
"""

from __future__ import annotations

import contextlib
import io
from typing import Any

with contextlib.redirect_stdout(io.StringIO()):
    import exudyn as _exudyn

# the submodules the plant uses, imported here so that nothing imports Exudyn around this file
from exudyn import itemInterface as _item_interface  # noqa: N813
from exudyn.advancedUtilities import CreateSymbolicUserFunction as _create_symbolic  # noqa: N813

# Typed as Any: Exudyn's bundled stubs do not match its bindings (keyword arguments of HT,
# the symbolic module, NumPy arrays where they say lists), so a type checker would flag
# correct calls; the plant's tests check these calls instead. This file is the untyped
# third-party boundary: the only place in the typed modules that declares Exudyn objects
# Any (elsewhere they come through these names, or are typed by small Protocols such as
# harness.robot.model.SymbolicReal).
exu: Any = _exudyn
ei: Any = _item_interface
CreateSymbolicUserFunction: Any = _create_symbolic

FAST = getattr(exu, "_compiledModuleName", "") == "exudynCPPfast"

__all__ = ["FAST", "CreateSymbolicUserFunction", "ei", "exu"]
