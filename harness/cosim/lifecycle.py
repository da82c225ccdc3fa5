"""The FMI start-up sequence of one component, for code that drives a component itself.

The master runs this sequence for every component of a system (with its connections and
initial transfers); a test, a benchmark or a script that steps one component alone calls
:func:`start_component` instead of repeating the five calls.
"""

from __future__ import annotations

from collections.abc import Mapping

from harness.cosim.component import Component, Value


def start_component(
    component: Component,
    start_time: float = 0.0,
    stop_time: float | None = None,
    values: Mapping[str, Value] | None = None,
    *,
    instantiate: bool = True,
) -> Component:
    """``instantiate`` (unless ``instantiate=False``), ``setup_experiment``,
    ``enter_initialization``, set ``values`` by port name, ``exit_initialization``; returns
    the component, ready for ``do_step(start_time, h)``.

    Values are set in initialization mode, where FMI 2.0 allows parameters and the inputs'
    start values alike; an error of ``exit_initialization`` (a value out of range) propagates.
    """
    if instantiate:
        component.instantiate()
    component.setup_experiment(start_time, stop_time)
    component.enter_initialization()
    for name, value in (values or {}).items():
        component.set_value(name, value)
    component.exit_initialization()
    return component


__all__ = ["start_component"]
