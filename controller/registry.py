"""Finding controllers: built-ins and plug-ins through the entry-point group."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from importlib.metadata import entry_points

from harness.common.errors import HarnessError

ENTRY_POINT_GROUP = "nao_harness.controllers"
# Families of controllers named ``PREFIX:ARGUMENT`` (``sb3:DIR/model.zip``): the entry point
# names a function ``ARGUMENT -> controller class``. Looked up by name, not imported here, so
# that the registry stays below every controller it finds.
FAMILY_GROUP = "nao_harness.controller_families"


@dataclass(frozen=True)
class ControllerEntry:
    name: str
    target: str  # "module:Class"
    origin: str  # distribution that registered it


def available() -> dict[str, ControllerEntry]:
    """Every registered controller, by name."""
    found: dict[str, ControllerEntry] = {}
    for ep in entry_points(group=ENTRY_POINT_GROUP):
        origin = ep.dist.name if ep.dist is not None else "?"
        found.setdefault(ep.name, ControllerEntry(ep.name, ep.value, origin))
    return dict(sorted(found.items()))


def load_class(name: str) -> type:
    """The controller class registered as ``name``; a clear error lists the known names.

    ``PREFIX:ARGUMENT`` names a member of a registered family: ``sb3:PATH`` is the controller
    of a saved Stable-Baselines3 model (:mod:`controller.sb3`), one per model file, that no
    fixed name can list."""
    prefix, colon, argument = name.partition(":")
    if colon and prefix.isidentifier():
        family = _family(prefix)
        if family is not None:
            return family(argument)
    entries = available()
    if name not in entries:
        known = ", ".join(entries) or "none"
        raise HarnessError(f"unknown controller {name!r}; known controllers: {known}")
    for ep in entry_points(group=ENTRY_POINT_GROUP, name=name):
        origin = entries[name].origin
        try:
            cls = ep.load()
        except Exception as exc:  # a plug-in that does not import: one line, not a traceback
            raise HarnessError(
                f"controller {name!r} (entry point {ep.value!r} of {origin}) cannot be imported: "
                f"{type(exc).__name__}: {' '.join(str(exc).split())}"
            ) from None
        _check_api(name, ep.value, origin, cls)
        return cls
    raise HarnessError(f"unknown controller {name!r}")  # pragma: no cover - raced uninstall


def _family(prefix: str) -> Callable[[str], type] | None:
    for ep in entry_points(group=FAMILY_GROUP, name=prefix):
        return ep.load()
    return None


def _check_api(name: str, target: str, origin: str, cls: object) -> None:
    """A plug-in's entry point must name a component class of kind controller."""
    from harness.cosim.component import Component

    if not (isinstance(cls, type) and issubclass(cls, Component)):
        raise HarnessError(
            f"controller {name!r} (entry point {target!r} of {origin}) is {cls!r}, not a "
            "controller class; the entry point must name a subclass of "
            "controller.base.Controller (or of harness.cosim.component.Component of kind "
            "controller)"
        )


def describe(name: str) -> str:
    """One line about a controller: its class's ``description`` or docstring's first line."""
    try:
        cls = load_class(name)
    except Exception as exc:  # a broken plug-in is listed, not fatal
        return f"(cannot load: {type(exc).__name__}: {exc})"
    text = getattr(cls, "description", "") or (cls.__doc__ or "").strip()
    return text.splitlines()[0] if text else ""
