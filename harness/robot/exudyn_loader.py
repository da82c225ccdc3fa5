"""Import Exudyn for the plant, without console output.

Exudyn chooses between its two compiled modules at the first ``import exudyn``: the fast one
(no range checks, AVX2) when ``sys.exudynFast`` is true or ``EXUDYN_MODULE=fast`` is set,
else the regular one. The plant uses the regular one: measured on the plant's benchmark the
fast module was within 5 % of it (inside the noise of the measurement), and the regular one
turns an indexing error into a Python exception instead of a crash. A user's choice is
honoured; the fast module's import message, which would end up in the CLI's output, is
swallowed.
"""

from __future__ import annotations

import contextlib
import io

with contextlib.redirect_stdout(io.StringIO()):
    import exudyn as exu

# the submodules the plant uses, imported here so that nothing imports Exudyn around this file
from exudyn import itemInterface as ei  # noqa: N813
from exudyn.advancedUtilities import CreateSymbolicUserFunction

FAST = getattr(exu, "_compiledModuleName", "") == "exudynCPPfast"

__all__ = ["FAST", "CreateSymbolicUserFunction", "ei", "exu"]
