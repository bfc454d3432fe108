"""One coupled run loop: nothing but :class:`mics_core.coupled_simulation.CoupledSimulation` steps the coupled system.

A second hand-written loop (workspace, particle placement, contact state, ``coupled_step`` and its guards) drifts
from the real one — a benchmark that copies it measures another step, a script that forgets the guards runs on
past a blow-up. This test reads every Python file of the repository and fails on a call of the stepping ritual's
pieces outside the two modules that own them.
"""

from __future__ import annotations

import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RITUAL = {"coupled_step", "place_particles", "CoupledWorkspace", "constrained_step"}
"""The pieces of the coupled stepping ritual."""
OWNERS = {"mics_core/coupling.py", "mics_core/coupled_simulation.py", "mics_core/rigid_constraint.py"}
"""Where they are defined and the one place that calls them."""


def _python_files():
    for folder in ("mics_core", "mics_study", "tests", "validation", "benchmarks"):
        yield from sorted((ROOT / folder).rglob("*.py"))


def _calls(path: Path) -> list[tuple[int, str]]:
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            name = node.func.id if isinstance(node.func, ast.Name) else getattr(node.func, "attr", None)
            if name in RITUAL:
                found.append((node.lineno, name))
    return found


def test_the_scanner_finds_a_hand_written_loop(tmp_path):
    """The check can fail: a file with the ritual is caught."""
    sample = tmp_path / "loop.py"
    sample.write_text("for n in range(3):\n    report = coupling.coupled_step(state, particles)\n", encoding="utf-8")
    assert _calls(sample) == [(2, "coupled_step")]


def test_no_coupled_loop_outside_the_simulation():
    offenders = []
    for path in _python_files():
        relative = path.relative_to(ROOT).as_posix()
        if relative in OWNERS:
            continue
        offenders += [f"{relative}:{line}: {name}(...)" for line, name in _calls(path)]
    assert not offenders, "step the coupled system with CoupledSimulation, not by hand:\n" + "\n".join(offenders)
