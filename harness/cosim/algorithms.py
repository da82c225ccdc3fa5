"""The stepping schemes of the master, as small strategy objects (after libcosim's algorithm).

The master owns time: it walks the communication points, applies events, records and
checks stop conditions. What happens within one communication step, and in which order the
components step, is the scheme's: :class:`GaussSeidel` or :class:`Jacobi`, each a
:class:`Algorithm`. Schemes and the delay they put on a connection ``a.y -> b.u``
(communication step h):

* **Jacobi**: every component gets its inputs from the outputs at t, then all step from t to
  t + h. Every connection carries a delay of one communication step.
* **Gauss-Seidel** (the default): components step one after the other in data-flow order and
  a component's inputs are read after its sources have stepped, i.e. at t + h: a connection
  whose source steps earlier has no delay. A loop is broken at the input of a component
  without direct feedthrough (a state-holding one, such as the plant), which steps first and
  reads the loop's value of t: that connection (the "back edge") carries one step of delay.
  The order, and the algebraic loops that are refused, are :mod:`harness.cosim.ordering`'s.

The values of the connections into a component move as :class:`Transfer` batches, one per
source component, grouped in a :class:`Stage` per component (:func:`make_stages`).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar, Protocol

from harness.cosim.component import Component, Move, Status, Value
from harness.cosim.ordering import Connection, data_flow_order

StepFn = Callable[[float, float], Status]


@dataclass
class Transfer:
    """Values moved from one source component to one target component, as one batch.

    ``getter``/``setter`` move the values as Python lists (initialisation compares them);
    ``fetch``/``store`` are what a step calls, ``store(fetch())``: the same pair, or for two
    FMUs a fetch into a buffer they share and a store from it (no Python objects between).
    """

    getter: Callable[[], list[Value]]
    setter: Callable[[Sequence[Value]], None]
    fetch: Callable[[], object]
    store: Callable[..., None]


@dataclass
class Stage:
    """A component and the transfers into it, from sources that step earlier first."""

    component: Component
    transfers: list[Transfer] = field(default_factory=list)


def make_stages(
    components: Mapping[str, Component], connections: Sequence[Connection], order: list[str]
) -> list[Stage]:
    """The stages of the components in ``order``, with their getters and setters built once."""
    position = {name: i for i, name in enumerate(order)}
    stages = []
    for name in order:
        stage = Stage(components[name])
        by_source: dict[str, list[Connection]] = {}
        for c in connections:
            if c.target == name:
                by_source.setdefault(c.source, []).append(c)
        # Sources that step earlier first: their values are the newest (t + h).
        for source in sorted(by_source, key=position.__getitem__):
            group = by_source[source]
            src = components[source]
            outputs, inputs = [c.source_port for c in group], [c.target_port for c in group]
            getter, setter = src.make_getter(outputs), stage.component.make_setter(inputs)
            pair = src.make_transfer(outputs, stage.component, inputs)
            fetch, store = pair if pair is not None else (getter, setter)
            stage.transfers.append(Transfer(getter, setter, fetch, store))
        stages.append(stage)
    return stages


def settle_initial_values(stages: list[Stage]) -> None:
    """Initialisation mode: transfer until nothing changes, then leave it stage by stage.

    An FMU computes its outputs from its inputs in initialisation mode, so the values are
    transferred repeatedly, at most one round per component (a chain of n components needs
    n - 1 rounds in the worst order, plus one that sees no change), as libcosim does; then
    every component leaves initialisation mode in this order with its inputs transferred
    just before. Initial values thus do not depend on the order of the components.
    """
    previous = None
    for _ in range(len(stages) + 1):
        values = []
        for stage in stages:
            for transfer in stage.transfers:
                v = transfer.getter()
                transfer.setter(v)
                values.append(v)
        if values == previous:
            break
        previous = values
    for stage in stages:
        for transfer in stage.transfers:
            transfer.setter(transfer.getter())
        stage.component.exit_initialization()


@dataclass
class StepPlan:
    """What one communication step does, looked up once per run.

    ``exchange``: called at the start of a step, before any component steps (None: no
    such exchange). ``steps``: per component in stepping order, the component, its
    ``do_step`` and the ``(fetch, store)`` moves to make just before it steps.
    """

    exchange: Callable[[], None] | None
    steps: list[tuple[Component, StepFn, list[Move]]]


class Algorithm(Protocol):
    """A stepping scheme: the order of the components and what one step moves when."""

    name: ClassVar[str]

    def stepping_order(
        self, components: Mapping[str, Component], connections: Sequence[Connection]
    ) -> list[str]:
        """The order the components step in (names)."""
        ...

    def initialization_order(
        self,
        components: Mapping[str, Component],
        connections: Sequence[Connection],
        stepping_order: list[str],
    ) -> list[str]:
        """The order the components leave initialisation mode in (data-flow order)."""
        ...

    def delays(self, connections: Sequence[Connection], order: list[str]) -> dict[str, int]:
        """The delay of each connection, in communication steps."""
        ...

    def step_plan(self, stages: list[Stage]) -> StepPlan:
        """The moves and steps of one communication step over ``stages``."""
        ...


class GaussSeidel:
    """Components step one after the other in data-flow order, each reading its inputs
    just before it steps (the newest values): no delay on a connection that follows it."""

    name: ClassVar[str] = "gauss-seidel"

    def stepping_order(
        self, components: Mapping[str, Component], connections: Sequence[Connection]
    ) -> list[str]:
        return data_flow_order(components, connections, True)

    def initialization_order(
        self,
        components: Mapping[str, Component],
        connections: Sequence[Connection],
        stepping_order: list[str],
    ) -> list[str]:
        return stepping_order

    def delays(self, connections: Sequence[Connection], order: list[str]) -> dict[str, int]:
        position = {name: i for i, name in enumerate(order)}
        return {str(c): 0 if position[c.source] < position[c.target] else 1 for c in connections}

    def step_plan(self, stages: list[Stage]) -> StepPlan:
        return StepPlan(
            None,
            [
                (st.component, st.component.do_step, [(tr.fetch, tr.store) for tr in st.transfers])
                for st in stages
            ],
        )


class Jacobi:
    """Every transfer reads the values of t first, then every component steps: one step of
    delay on every connection, so any stepping order gives the same values."""

    name: ClassVar[str] = "jacobi"

    def stepping_order(
        self, components: Mapping[str, Component], connections: Sequence[Connection]
    ) -> list[str]:
        return list(components)  # every connection is delayed: any order is the same

    def initialization_order(
        self,
        components: Mapping[str, Component],
        connections: Sequence[Connection],
        stepping_order: list[str],
    ) -> list[str]:
        # Initialisation in data-flow order whatever the scheme, so that initial values do
        # not depend on the order of the components in the file.
        return data_flow_order(components, connections, False)

    def delays(self, connections: Sequence[Connection], order: list[str]) -> dict[str, int]:
        return {str(c): 1 for c in connections}

    def step_plan(self, stages: list[Stage]) -> StepPlan:
        # One flat list of every transfer: all fetched (the values of t), then all stored.
        getters = [tr.fetch for st in stages for tr in st.transfers]
        setters = [tr.store for st in stages for tr in st.transfers]
        buffered = all(
            tr.fetch is not tr.getter for st in stages for tr in st.transfers
        )  # every fetch fills a buffer and returns nothing
        if buffered:  # FMU to FMU: fetch into the shared buffers, then store

            def exchange() -> None:
                for fetch in getters:
                    fetch()
                for store in setters:
                    store()

        else:

            def exchange() -> None:
                values = [getter() for getter in getters]
                for setter, v in zip(setters, values, strict=True):
                    setter(v)

        return StepPlan(exchange, [(st.component, st.component.do_step, []) for st in stages])


ALGORITHMS: dict[str, Algorithm] = {a.name: a for a in (GaussSeidel(), Jacobi())}
"""The schemes by the name a system file gives (``[experiment] algorithm``)."""
