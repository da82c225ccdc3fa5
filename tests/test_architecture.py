"""The layers of the package, checked on the source: who may import whom, and no cycles.

An AST walk over ``harness/``, ``controller/`` and ``gp/`` collects every import between
their modules, at the top of a module or inside a function (a lazy import is still a
dependency), except those under ``if TYPE_CHECKING:``. Two rules:

* the low layers import nothing above them: ``harness.common`` and the co-simulation core
  ``harness.cosim`` only themselves; the robot (``harness.robot``) and sensing
  (``harness.sensing``) only those and each other; nothing below the CLI imports it;
* no module reaches itself through its imports (no cycle, of any length).
"""

from __future__ import annotations

import ast
from pathlib import Path

from harness.cosim.ordering import strongly_connected

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("harness", "controller", "gp")

# layer -> the layers (module prefixes) it may import besides itself
ALLOWED_BELOW = {
    "harness.common": ("harness.common",),
    "harness.cosim": ("harness.common", "harness.cosim"),
    "harness.robot": ("harness.common", "harness.cosim", "harness.robot"),
    "harness.sensing": ("harness.common", "harness.cosim", "harness.robot", "harness.sensing"),
}
CLI = "harness.cli"


def module_files() -> dict[str, Path]:
    found = {}
    for package in PACKAGES:
        for path in (ROOT / package).rglob("*.py"):
            parts = path.relative_to(ROOT).with_suffix("").parts
            name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
            found[name] = path
    return found


def _is_type_checking(node: ast.If) -> bool:
    test = node.test
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING"
    )


def imports_of(name: str, path: Path, modules: dict[str, Path]) -> set[str]:
    """The project modules ``name`` imports (a package's ``__init__`` counts as a module)."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found: set[str] = set()

    def visit(node: ast.AST) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, ast.If) and _is_type_checking(child):
                for other in child.orelse:
                    visit(other)
                continue
            if isinstance(child, ast.Import):
                targets = [alias.name for alias in child.names]
            elif isinstance(child, ast.ImportFrom):
                base = child.module or ""
                if child.level:
                    anchor = package.split(".")[: len(package.split(".")) - child.level + 1]
                    base = ".".join([*anchor, *([base] if base else [])])
                targets = [base] + [f"{base}.{alias.name}" for alias in child.names]
            else:
                visit(child)
                continue
            for target in targets:
                # the deepest project module the name lies in (a.b.c -> a.b if c is a name)
                while target and target not in modules:
                    target = target.rpartition(".")[0]
                if target and target != name:
                    found.add(target)

    visit(ast.parse(path.read_text(), filename=str(path)))
    return found


def import_graph() -> dict[str, set[str]]:
    modules = module_files()
    return {name: imports_of(name, path, modules) for name, path in modules.items()}


def layer_of(module: str) -> str | None:
    for layer in (*ALLOWED_BELOW, CLI):
        if module == layer or module.startswith(layer + "."):
            return layer
    return None


def within(module: str, prefixes: tuple[str, ...]) -> bool:
    return any(module == p or module.startswith(p + ".") for p in prefixes)


def test_low_layers_import_nothing_above_them() -> None:
    wrong = []
    for module, targets in sorted(import_graph().items()):
        layer = layer_of(module)
        for target in sorted(targets):
            if layer in ALLOWED_BELOW and not within(target, ALLOWED_BELOW[layer]):
                wrong.append(f"{module} -> {target}")
            elif layer != CLI and within(target, (CLI,)):
                wrong.append(f"{module} -> {target} (the CLI)")
    assert not wrong, "imports into a higher layer:\n" + "\n".join(wrong)


def find_cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (the master's Tarjan)."""
    names = sorted(set(graph).union(*graph.values()))
    edges = {(module, target) for module, targets in graph.items() for target in targets}
    return [sorted(c) for c in strongly_connected(names, edges) if len(c) > 1]


def test_no_import_cycles() -> None:
    cycles = find_cycles(import_graph())
    assert not cycles, "import cycles:\n" + "\n".join(" <-> ".join(c) for c in cycles)


def test_the_checks_can_fail() -> None:
    # a cycle of three and a module importing itself only (not a cycle)
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"d", "a"}}
    assert find_cycles(graph) == [["a", "b", "c"]]
    assert layer_of("harness.cosim.master") == "harness.cosim"
    assert not within("controller.ik", ALLOWED_BELOW["harness.robot"])


def test_no_module_is_over_500_lines() -> None:
    long = {
        name: n
        for name, path in module_files().items()
        if (n := len(path.read_text().splitlines())) > 500
    }
    assert not long, f"modules over 500 lines: {long}"


def third_party_imports(path: Path) -> set[str]:
    """Top-level names of every module ``path`` imports, lazily or not."""
    found: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        if isinstance(node, ast.Import):
            found.update(alias.name.partition(".")[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
            found.add(node.module.partition(".")[0])
    return found


def test_only_the_cli_speaks_click() -> None:
    """The command line is one package: the library below it takes arguments and raises
    errors that name them, and never defines options (so it can be used without click)."""
    wrong = [
        name
        for name, path in sorted(module_files().items())
        if not within(name, (CLI,)) and "click" in third_party_imports(path)
    ]
    assert not wrong, "modules outside harness.cli that import click: " + ", ".join(wrong)
