"""Library errors in the words of the command line."""

from __future__ import annotations

import contextlib
from collections.abc import Iterator

from harness.common.errors import HarnessError, ParameterError


@contextlib.contextmanager
def option_names(**options: str) -> Iterator[None]:
    """A :class:`ParameterError` raised inside names the command's options (``seed`` ->
    ``--seed``) instead of the library's parameters; still one line (exit status 2)."""
    try:
        yield
    except ParameterError as exc:
        raise HarnessError(exc.message(options)) from None
