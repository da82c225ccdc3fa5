"""Library errors in the words of the command line."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from harness.common.errors import HarnessError, ParameterError


def option_name(parameter: str) -> str:
    """The option that sets a library parameter, by click's rule: ``decision_interval`` ->
    ``--decision-interval``. Options named otherwise are given to :func:`option_names`."""
    return "--" + parameter.replace("_", "-")


def cli_message(exc: HarnessError) -> str:
    """The one-line message of a user error, a library parameter named as its option."""
    if isinstance(exc, ParameterError):
        return exc.message({p: option_name(p) for p in exc.parameters})
    return str(exc)


@contextlib.contextmanager
def option_names(**options: str) -> Iterator[None]:
    """A :class:`ParameterError` raised inside names the command's options (``seed`` ->
    ``--seed``) instead of the library's parameters; still one line (exit status 2)."""
    try:
        yield
    except ParameterError as exc:
        named = {p: options.get(p, option_name(p)) for p in exc.parameters}
        raise HarnessError(exc.message(named)) from None
