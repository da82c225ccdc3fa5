"""Import a library without the heavy modules it imports but this project never calls.

filterpy's package ``__init__`` imports every filter it has, and with them ``filterpy.stats``
(which calls ``scipy.stats`` when it is imported), ``scipy.sparse``, ``scipy.ndimage`` and
``scipy.linalg``: most of a ``harness evaluate`` start-up, while the harness uses only
``KalmanFilter``, which calls none of them. :func:`deferred_imports` puts stand-ins for
the named modules in ``sys.modules`` while such an import runs and removes them after: a
name the library takes from them (``from scipy.stats import norm``, ``import scipy.linalg
as linalg``) is bound to a stand-in that imports the real module on its first use and
forwards to it. Nothing is changed for code that imports those modules itself, before or
after.
"""

from __future__ import annotations

import contextlib
import importlib
import sys
import threading
import types
from collections.abc import Callable, Iterator
from typing import cast

_LOCK = threading.Lock()


class _Deferred:
    """Stands for ``module.name`` until it is used, then forwards to the real object."""

    __slots__ = ("_module", "_name", "_target")

    def __init__(self, module: str, name: str) -> None:
        self._module = module
        self._name = name
        self._target: object = None

    def _resolve(self) -> object:
        if self._target is None:
            if isinstance(sys.modules.get(self._module), _StandIn):
                raise ImportError(
                    f"{self._module}.{self._name} was used while its import was deferred"
                )
            self._target = getattr(importlib.import_module(self._module), self._name)
        return self._target

    def __getattr__(self, item: str) -> object:
        return getattr(self._resolve(), item)

    def __call__(self, *args: object, **kwargs: object) -> object:
        return cast("Callable[..., object]", self._resolve())(*args, **kwargs)

    def __repr__(self) -> str:
        return f"<deferred {self._module}.{self._name}>"


class _StandIn(types.ModuleType):
    """A module in ``sys.modules`` only while the deferring import runs."""

    def __getattr__(self, name: str) -> object:
        if name.startswith("__"):
            raise AttributeError(name)
        if sys.modules.get(self.__name__) is not self:
            # the import is over: this object is bound to a name somewhere; forward
            return getattr(importlib.import_module(self.__name__), name)
        sub = sys.modules.get(f"{self.__name__}.{name}")
        if isinstance(sub, _StandIn):
            return sub
        return _Deferred(self.__name__, name)


@contextlib.contextmanager
def deferred_imports(*modules: str) -> Iterator[None]:
    """While the block runs, ``modules`` not imported yet are stand-ins (see the module)."""
    with _LOCK:
        installed = {}
        for name in modules:
            if name not in sys.modules:
                installed[name] = sys.modules[name] = _StandIn(name)
        try:
            yield
        finally:
            for name, stand_in in installed.items():
                if sys.modules.get(name) is stand_in:
                    del sys.modules[name]
