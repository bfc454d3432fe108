"""A fast fake of ``mics_core.cases.fixed_cylinder.run`` for the drag-study tests (plus tests of the fake).

The fake honours the fixed-cylinder solver contract — ``run(case, progress=None)`` returning a
:class:`~mics_core.cases.fixed_cylinder.FixedCylinderResult` (the core's own dataclass, so every
attribute is there), ``progress(step, steps, drag_coefficient)`` after each sample, and
``SimulationDiverged`` on blow-up — with a deterministic synthetic history sampled at
``SAMPLES`` points (not at every step of the real run, to stay fast):

    C_d(t) = C_d∞ (1 + 2 exp(−t/τ)),  τ = 2 d/U,  C_d∞ = (1 + 10 Re^(−2/3)) (1 + 1/N)   (N cells per d)
    C_l(t) = 0 below Re 47; above, 0.3 sin(2π St t) with St = 0.97 × Williamson(Re)
    momentum-exchange C_d = 1.1 C_d,  C_l likewise

so the window mean of C_d is (1 + 1/N) × White(Re) up to the decayed transient, and St is reported
(as the value it was built with) only where the fake sheds.

Variants (use as ``file.py:<name>``): ``run``; ``run_diverging`` (raises SimulationDiverged for
Re ≥ 150); ``run_without_momentum_exchange`` (a result object lacking the momentum-exchange
attributes, as an older core would return).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from mics_core.cases.fixed_cylinder import FixedCylinderCase, FixedCylinderResult, white_drag, williamson_strouhal
from mics_core.grid import Grid
from mics_core.simulation import SimulationDiverged

SAMPLES = 200
RELAXATION = 2.0  # τ [d/U]
SHEDDING_AMPLITUDE = 0.3


def fake_reference(name: str = "run") -> str:
    return f"{Path(__file__).resolve()}:{name}"


def expected_drag(case) -> float:
    """The fake's converged C_d: White × (1 + 1/N)."""
    return float(white_drag(case.reynolds)) * (1.0 + 1.0 / case.cells_per_diameter)


def expected_strouhal(case) -> float:
    return 0.97 * float(williamson_strouhal(case.reynolds)) if case.reynolds >= 47.0 else math.nan


def _result(case: FixedCylinderCase, progress=None) -> FixedCylinderResult:
    time = np.linspace(case.duration / SAMPLES, case.duration, SAMPLES)
    drag = expected_drag(case) * (1.0 + 2.0 * np.exp(-time / RELAXATION))
    strouhal = expected_strouhal(case)
    lift = SHEDDING_AMPLITUDE * np.sin(2.0 * math.pi * strouhal * time) if math.isfinite(strouhal) else np.zeros_like(time)
    if progress is not None:
        for index in (0, SAMPLES // 2, SAMPLES - 1):
            progress(index + 1, SAMPLES, float(drag[index]))
    window = time >= time[-1] - case.averaging_window - 1e-9
    half = int(window.sum()) // 2
    mean = float(drag[window].mean())
    nx = int(round((case.upstream + case.downstream) * case.cells_per_diameter))
    ny = int(round(case.height * case.cells_per_diameter))
    h = case.spacing
    return FixedCylinderResult(
        case=case, time=time, drag_coefficient=drag, lift_coefficient=lift,
        drag_coefficient_momentum_exchange=1.1 * drag, lift_coefficient_momentum_exchange=1.1 * lift,
        mean_drag=mean, mean_lift=float(lift[window].mean()), mean_drag_momentum_exchange=1.1 * mean,
        drag_drift=float((drag[window][half:].mean() - drag[window][:half].mean()) / mean),
        lift_amplitude=float(0.5 * (lift[window].max() - lift[window].min())),
        strouhal=strouhal, strouhal_fft=strouhal * 1.01 if math.isfinite(strouhal) else math.nan,
        blockage=case.blockage, time_step=case.resolved_time_step(), steps=SAMPLES, cells=nx * ny, wall_time=0.01,
        grid=Grid(nx, ny, nx * h, ny * h), max_pressure_iterations=3,
        drag_control_volume={1.0: 1.02 * mean, 2.0: 1.01 * mean} if not math.isfinite(strouhal) else {},
    )


def run(case, progress=None):
    return _result(case, progress)


def run_diverging(case, progress=None):
    if case.reynolds >= 150.0:
        raise SimulationDiverged(f"fixed cylinder Re = {case.reynolds:g}: step 37, t = 1.1 s: Courant number 1.3 exceeds 1 (Δt = 0.03 s)")
    return _result(case, progress)


def run_without_momentum_exchange(case, progress=None):
    full = _result(case, progress)
    values = {field.name: getattr(full, field.name) for field in dataclasses.fields(full)
              if "momentum_exchange" not in field.name}
    return SimpleNamespace(**values)


# ---------------------------------------------------------------------------------------------- tests of the fake


def test_fake_returns_the_cores_result_type_with_every_attribute():
    case = FixedCylinderCase(reynolds=40.0, cells_per_diameter=10, duration=20.0, averaging_window=5.0)
    calls = []
    result = run(case, progress=lambda *arguments: calls.append(arguments))
    assert isinstance(result, FixedCylinderResult)
    assert all(len(arguments) == 3 for arguments in calls) and calls[-1][:2] == (SAMPLES, SAMPLES)
    assert result.mean_drag == pytest.approx(expected_drag(case), rel=1e-3)
    assert math.isnan(result.strouhal)
    assert len(result.time) == len(result.drag_coefficient) == result.steps


def test_fake_sheds_above_re_47_only():
    assert math.isnan(expected_strouhal(FixedCylinderCase(reynolds=40.0)))
    shedding = run(FixedCylinderCase(reynolds=100.0, cells_per_diameter=10, duration=20.0, averaging_window=10.0))
    assert shedding.strouhal == expected_strouhal(shedding.case) and shedding.lift_amplitude > 0.29
