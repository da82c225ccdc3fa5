"""FMI status codes of an FMU turned into :class:`~harness.cosim.component.Status`, messages
and errors; the FMU's log, routed to the component that logged.

An FMU reports failure twice: by the status a call returns and, often, by a message it
logs through the ``fmi2CallbackLogger``. :class:`FMIStatusHandling` (mixed into
:class:`harness.cosim.fmu.FMUComponent`) keeps the last logged error, turns a non-OK status
into a :class:`Status` (with ``message`` set), raises :class:`ComponentError` where a call
cannot report a status, and tracks the life-cycle state that FMI allows calls in.
"""

from __future__ import annotations

import ctypes
import itertools
import logging
import weakref
from collections import deque
from typing import Protocol

import fmpy
from fmpy.fmi2 import (
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackLoggerTYPE,
)

from harness.cosim.component import ComponentError, Status

log = logging.getLogger("harness.cosim.fmu")

_STATUS_LABEL = ("ok", "warning", "discard", "error", "fatal", "pending")

# Life-cycle states, for the calls FMI allows in each (fmi2Terminate only once initialised,
# nothing at all after fmi2Fatal).
NEW, LOADED, INSTANTIATED, INITIALIZING, STEPPING, FAILED, BROKEN, CLOSED = range(8)


def one_line(text: object) -> str:
    """``text`` on one line (an error message of a tool often spans several)."""
    return " ".join(part.strip() for part in str(text).splitlines() if part.strip())


# ---- logging from the FMU -----------------------------------------------------------------


class _Logs(Protocol):
    def _on_log(self, status: int, category: str, text: str) -> None: ...


# FMPy's native logger proxy (which formats the variadic message) forwards to ONE Python
# function for the whole process. So every FMUComponent shares this dispatcher and puts a
# token in componentEnvironment that tells the dispatcher which component logged. Once it is
# installed, FMUs that other code runs with FMPy's default callbacks log here too (through
# `logging` instead of print); code that installs its own logger with FMPy takes the proxy
# over, and a failed FMUComponent then reports the generic "fmi2DoStep returned error".
_BY_TOKEN: dict[int, weakref.ref[_Logs]] = {}
_TOKENS = itertools.count(1)
_LEVELS = (
    logging.DEBUG,
    logging.WARNING,
    logging.INFO,
    logging.ERROR,
    logging.ERROR,
    logging.DEBUG,
)


def log_token(component: _Logs) -> int:
    """A token for ``componentEnvironment`` that routes the FMU's log to ``component``.

    The dispatcher holds the component weakly; the token is dropped when it is collected.
    """
    token = next(_TOKENS)
    _BY_TOKEN[token] = weakref.ref(component)
    weakref.finalize(component, _BY_TOKEN.pop, token, None)
    return token


def _dispatch_log(
    env: int | None,
    instance: bytes | None,
    status: int,
    category: bytes | None,
    message: bytes | None,
) -> None:
    # Called from C: an exception here would only print a traceback, so swallow everything.
    try:
        text = message.decode("utf-8", "replace") if message else ""
        cat = category.decode("utf-8", "replace") if category else ""
        ref = _BY_TOKEN.get(env or 0)
        comp = ref() if ref is not None else None
        if comp is not None:
            comp._on_log(status, cat, text)
        else:
            who = instance.decode("utf-8", "replace") if instance else "FMU"
            level = _LEVELS[status] if 0 <= status < len(_LEVELS) else logging.ERROR
            log.log(level, "%s [%s]: %s", who, cat, text)
    except Exception:  # pragma: no cover - defensive
        pass


LOGGER_CALLBACK = fmi2CallbackLoggerTYPE(_dispatch_log)
ALLOCATE = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
FREE = fmi2CallbackFreeMemoryTYPE(fmpy.free)


# ---- status handling ----------------------------------------------------------------------


class FMIStatusHandling:
    """Status, message and life-cycle state of an FMU instance (a mixin of FMUComponent).

    ``message``: after a failed call, the FMU's last logged error (or a generic text);
    ``messages``: the last log lines of the FMU. ``_state`` is one of the life-cycle states
    of this module; ``_handle`` is dropped after fmi2Fatal, so that no later call reaches it.
    """

    name: str
    message: str
    messages: deque[tuple[Status | int, str, str]]
    _error_text: str | None
    _state: int
    _handle: ctypes.c_void_p | None

    def _on_log(self, status: int, category: str, text: str) -> None:
        self.messages.append((status, category, text))
        if status >= Status.DISCARD:
            self._error_text = text
            log.debug("%s [%s]: %s", self.name, category, text)
        elif status == Status.WARNING:
            log.warning("%s [%s]: %s", self.name, category, text)
        else:
            log.debug("%s [%s]: %s", self.name, category, text)

    def _take_message(self, fname: str, status: int) -> str:
        text = self._error_text
        self._error_text = None
        if text:
            return one_line(text)
        label = _STATUS_LABEL[status] if 0 <= status < 6 else f"illegal status {status}"
        return f"{fname} returned {label}"

    def _status(self, fname: str, status: int) -> Status:
        """Turn a non-OK FMI status into a :class:`Status`, log warnings, keep the message."""
        if status == Status.WARNING:
            text = self._error_text
            self._error_text = None
            if not text:
                log.warning("%s: %s returned warning", self.name, fname)
            return Status.WARNING
        if not 0 <= status <= 5 or status == Status.PENDING:
            # Asynchronous stepping is never requested, so pending is as wrong as an
            # illegal code: report an error rather than wait for a step that may not come.
            self.message = self._take_message(fname, status)
            self._state = FAILED
            return Status.ERROR
        st = Status(status)
        self.message = self._take_message(fname, status)
        if st is Status.FATAL:
            # FMI allows no further call after fmi2Fatal: dropping the handle makes every
            # later call refuse (getters raise, do_step returns FATAL) without reaching it.
            self._state = BROKEN
            self._handle = None
        elif st is Status.ERROR:
            self._state = FAILED
        return st

    def _check(self, fname: str, status: int) -> None:
        """Raise :class:`ComponentError` for a status worse than warning."""
        st = self._status(fname, status)
        if st > Status.WARNING:
            raise ComponentError(
                f"component {self.name!r}: {fname}: {self.message}", st, component=self.name
            )

    def _not_instantiated(self) -> ComponentError:
        if self._state == BROKEN:
            return ComponentError(
                f"component {self.name!r} reported fmi2Fatal ({self.message}); "
                "no further call is allowed",
                Status.FATAL,
            )
        return ComponentError(
            f"component {self.name!r} is not instantiated (call instantiate first)", Status.ERROR
        )
