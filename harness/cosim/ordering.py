"""Data-flow analysis of a system: the order components step in, and its algebraic loops.

A connection ``a.y -> b.u`` makes ``a`` a source of ``b``. Feedthrough is taken per output
(FMI ModelStructure; :meth:`Component.output_dependencies` for native components), so a
loop between components is an algebraic loop only when it closes at port level (an input
that feeds an output directly, all the way round): Gauss-Seidel refuses it, Jacobi accepts
it. A loop that closes only between components is broken at an input that feeds no output
directly (a state-holding component, such as the plant, which then steps first and reads
the loop's value of t), else at the connection into the component listed first. Ties are
broken by the order the components were added, so that the order is reproducible.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from harness.common.errors import HarnessError
from harness.cosim.component import Component


@dataclass(frozen=True)
class Connection:
    """Output ``source.source_port`` feeds input ``target.target_port``."""

    source: str  # component name
    source_port: str
    target: str
    target_port: str

    def __str__(self) -> str:
        return f"{self.source}.{self.source_port} -> {self.target}.{self.target_port}"


def data_flow_order(
    components: Mapping[str, Component],
    connections: Sequence[Connection],
    refuse_algebraic_loops: bool,
) -> list[str]:
    """The components in data-flow order: a source before its targets, loops broken where
    the delay lands on a state (see the module's docstring); the names, reproducibly.

    ``refuse_algebraic_loops``: raise :class:`HarnessError` for a loop that closes at port
    level (Gauss-Seidel cannot order it; Jacobi only initialises in this order).
    """
    names = list(components)
    deps = {name: c.output_dependencies() for name, c in components.items()}
    if refuse_algebraic_loops:
        loop = algebraic_loop(components, connections, deps)
        if loop is not None:
            raise HarnessError(
                f"algebraic loop {loop}: every input on it feeds an output directly, "
                "so gauss-seidel cannot order it; use algorithm = 'jacobi'"
            )
    feeds = {name: {i for inputs in d.values() for i in inputs} for name, d in deps.items()}
    ends: dict[tuple[str, str], set[str]] = {}
    for c in connections:
        ends.setdefault((c.source, c.target), set()).add(c.target_port)
    edges = set(ends)
    # A loop between components is broken where the delay lands on a state: at a
    # connection whose inputs feed no output directly (the plant, a filter).
    relaxed = set(edges)
    for scc in strongly_connected(names, edges):
        if len(scc) > 1 or (scc[0], scc[0]) in edges:
            members = set(scc)
            for s, d in edges:
                if s in members and d in members and not ends[(s, d)] & feeds[d]:
                    relaxed.discard((s, d))
    # What is left closes between components only (no port-level loop), or is an
    # algebraic loop that Jacobi initialises: break it at the connections into the
    # component listed first, so that the order is still reproducible.
    position = {name: i for i, name in enumerate(names)}
    for scc in strongly_connected(names, relaxed):
        if len(scc) > 1 or (scc[0], scc[0]) in relaxed:
            members = set(scc)
            for s, d in list(relaxed):
                if s in members and d in members and position[s] >= position[d]:
                    relaxed.discard((s, d))
    return topological(names, relaxed)


def algebraic_loop(
    components: Mapping[str, Component],
    connections: Sequence[Connection],
    deps: Mapping[str, Mapping[str, tuple[str, ...]]],
) -> str | None:
    """A loop at port level (connections and direct feedthrough), as text, or None."""
    nodes: list[str] = []
    edges: set[tuple[str, str]] = set()
    for name, component in components.items():
        nodes.extend(f"{name}.{p.name}" for p in component.port_list)
        for output, inputs in deps[name].items():
            edges.update((f"{name}.{i}", f"{name}.{output}") for i in inputs)
    edges.update(
        (f"{c.source}.{c.source_port}", f"{c.target}.{c.target_port}") for c in connections
    )
    for scc in strongly_connected(nodes, edges):
        if len(scc) < 2:
            continue
        members = set(scc)
        successors = {n: sorted(d for s, d in edges if s == n and d in members) for n in scc}
        path, seen = [scc[0]], {scc[0]: 0}
        while True:  # walk inside the component until a port repeats: that is a loop
            nxt = successors[path[-1]][0]
            if nxt in seen:
                cycle = path[seen[nxt] :]
                break
            seen[nxt] = len(path)
            path.append(nxt)
        comps = [cycle[0].partition(".")[0]]
        for port in cycle[1:]:
            owner = port.partition(".")[0]
            if owner != comps[-1]:
                comps.append(owner)
        if comps[-1] == comps[0] and len(comps) > 1:
            comps.pop()
        rotate = min(range(len(comps)), key=lambda i: list(components).index(comps[i]))
        comps = comps[rotate:] + comps[:rotate]
        return f"{' -> '.join([*comps, comps[0]])} (through {' -> '.join(cycle)})"
    return None


def strongly_connected(names: list[str], edges: set[tuple[str, str]]) -> list[list[str]]:
    """Tarjan's strongly connected components (iterative), each in insertion order."""
    successors: dict[str, list[str]] = {n: [] for n in names}
    for s, d in edges:
        successors[s].append(d)
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    on_stack: set[str] = set()
    stack: list[str] = []
    result: list[list[str]] = []
    counter = 0
    for root in names:
        if root in index:
            continue
        work = [(root, 0)]
        while work:
            node, i = work.pop()
            if i == 0:
                index[node] = low[node] = counter
                counter += 1
                stack.append(node)
                on_stack.add(node)
            recurse = False
            for j in range(i, len(successors[node])):
                nxt = successors[node][j]
                if nxt not in index:
                    work.append((node, j + 1))
                    work.append((nxt, 0))
                    recurse = True
                    break
                if nxt in on_stack:
                    low[node] = min(low[node], index[nxt])
            if recurse:
                continue
            if low[node] == index[node]:
                scc = []
                while True:
                    w = stack.pop()
                    on_stack.discard(w)
                    scc.append(w)
                    if w == node:
                        break
                result.append(sorted(scc, key=names.index))
            if work:
                parent = work[-1][0]
                low[parent] = min(low[parent], low[node])
    return result


def topological(names: list[str], edges: set[tuple[str, str]]) -> list[str]:
    """Kahn's algorithm; ties broken by insertion order so the order is reproducible."""
    indegree = {n: 0 for n in names}
    for _, d in edges:
        indegree[d] += 1
    order: list[str] = []
    ready = [n for n in names if indegree[n] == 0]
    while ready:
        ready.sort(key=names.index)
        node = ready.pop(0)
        order.append(node)
        for s, d in sorted(edges):
            if s == node:
                indegree[d] -= 1
                if indegree[d] == 0:
                    ready.append(d)
    return order
