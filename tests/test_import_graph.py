"""Static import graphs of the two packages (via ``ast``, function-level imports included): no cycles,
and the solver imports nothing of the study service or of its heavy dependencies."""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent

FORBIDDEN_IN_CORE = ("mics_study", "pydantic", "pandas", "typer", "joblib")
"""Top-level packages mics_core must never import (the solver is numpy, numba, scipy, h5py only)."""


def module_name(package: str, path: Path) -> str:
    relative = path.relative_to(ROOT).with_suffix("")
    parts = list(relative.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def imported_names(module: str, path: Path) -> set[str]:
    """Every module named by an import statement anywhere in the file (absolute names)."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    is_package = path.name == "__init__.py"
    names: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module or ""
            names.add(prefix)
            names.update(f"{prefix}.{alias.name}" for alias in node.names)  # `from pkg import module`
    return names


def import_graph(package: str) -> tuple[dict[str, set[str]], dict[str, set[str]]]:
    """(module → intra-package modules it imports, module → every name it imports)."""
    files = {module_name(package, path): path for path in (ROOT / package).rglob("*.py") if "__pycache__" not in path.parts}
    graph: dict[str, set[str]] = {}
    everything: dict[str, set[str]] = {}
    for module, path in files.items():
        names = imported_names(module, path)
        everything[module] = names
        graph[module] = {name for name in names if name in files and name != module}
    return graph, everything


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One import cycle as a list of modules (first = last), or None."""
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for target in sorted(graph.get(node, ())):
            if state.get(target) == 1:
                return stack[stack.index(target):] + [target]
            if state.get(target) is None:
                found = visit(target)
                if found:
                    return found
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if state.get(node) is None:
            found = visit(node)
            if found:
                return found
    return None


def test_cycle_finder_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set(), "c": {"a", "b"}}) is None


def test_relative_imports_resolve_to_package_modules():
    graph, _ = import_graph("mics_study")
    assert "mics_study.registry" in graph["mics_study.spec"]
    assert "mics_study.case_types.base" in graph["mics_study.case_types.settling_disc"]


@pytest.mark.parametrize("package", [
    "mics_core",
    "mics_study",
])
def test_no_import_cycles(package):
    graph, _ = import_graph(package)
    assert graph, f"no modules found in {package}"
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle in {package}: {' → '.join(cycle)}"


def test_core_imports_nothing_of_the_service():
    _, everything = import_graph("mics_core")
    offenders = sorted(f"{module} imports {name}" for module, names in everything.items() for name in names
                       if name.split(".")[0] in FORBIDDEN_IN_CORE)
    assert not offenders, "\n".join(offenders)
