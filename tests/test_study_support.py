"""A fast fake of ``mics_core.cases.incipient_motion.run`` for the study tests (plus tests of the fake).

The fake honours the solver contract (``run(case, output_path=None, progress=None) -> result`` with
``time_series`` keyed by TIME_SERIES_UNITS, ``events`` keyed by EVENT_NAMES, ``statistics``,
``output_path``; ``SimulationDiverged`` on blow-up) with a deterministic synthetic series:

    r0   = 0.4 (s − 1)/1.5                       (the fake's critical pressure-drop ratio)
    t_C1 = A (1 + 2/N)/(r − r0),  A = 0.02 s      (N = cells per diameter; NaN when r ≤ r0
                                                   or when t_C1 is after the end of the run)
    t_D = 0.8 t_C1, t_D* = 2.5 t_C1, t_C2 = 1.5 t_C1

and a hold_release run reports the held grain's steady moment balance D_m = HELD_MOMENT_SLOPE (r − r0)
(``hold_rolling_criterion_with_torque``, zero exactly at r0; a hold_oscillatory run the quasi-steady peak
HELD_MOMENT_SLOPE (r + a − r0), zero at the amplitude a = r0 − r),

so onset time decreases with the pressure-drop ratio, converges at first order in 1/N (Richardson
extrapolation gives A/(r − r0)), and within a horizon H rolling happens iff r ≥ r0 + A(1 + 2/N)/H.

Every call writes ``start-*`` and ``done-*`` marker files in ``<output_path.parent>/invocations``
so tests can count solver invocations across processes. Variants (use as ``file.py:<name>``):
``run`` (instant), ``run_slow`` (0.4 s), ``run_sleeping`` (60 s, for timeouts), ``run_diverging``
(raises SimulationDiverged when r ≥ 1.5), and for the fault-injection tests ``run_timed``
(MICS_FAKE_SECONDS, records ``overlap-*`` markers if two solvers run one case at once),
``run_lingering`` (finishes, then outlives its timeout), ``run_then_kill_study`` (SIGKILLs the
study right after one case's result.json appears) and ``run_not_steady`` (a hold that never becomes steady
when r ≥ 1: raises a ``SteadinessNotReached``).
"""

from __future__ import annotations

import math
import os
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from mics_core.cases.incipient_motion import EVENT_NAMES, TIME_SERIES_UNITS

try:
    from mics_core.simulation import SimulationDiverged
except ImportError:  # the core's run loop does not exist yet

    class SimulationDiverged(RuntimeError):
        """Stand-in for mics_core.simulation.SimulationDiverged."""


FAKE_REFERENCE = f"{Path(__file__).resolve()}:run"
ONSET_CONSTANT = 0.02  # A [s]
HELD_MOMENT_SLOPE = 4.0  # dD_m/dr of the fake's held grain [1]


def fake_reference(name: str = "run") -> str:
    return f"{Path(__file__).resolve()}:{name}"


def critical_ratio(specific_gravity: float) -> float:
    return 0.4 * (specific_gravity - 1.0) / 1.5


def onset_time(case) -> float:
    excess = case.pressure_drop_ratio - critical_ratio(case.specific_gravity)
    if excess <= 0:
        return math.nan
    value = ONSET_CONSTANT * (1.0 + 2.0 / case.cells_per_diameter) / excess
    duration = case.forcing_steps * (case.time_step or 2.0e-4)
    return value if value <= duration else math.nan


def threshold_within(case, horizon: float) -> float:
    """The fake's exact smallest ratio with onset within ``horizon``."""
    return critical_ratio(case.specific_gravity) + ONSET_CONSTANT * (1.0 + 2.0 / case.cells_per_diameter) / horizon


@dataclass
class FakeResult:
    time_series: dict
    events: dict
    statistics: dict
    output_path: Path | None


def _marker(output_path, kind: str) -> None:
    if output_path is None:
        return
    folder = Path(output_path).parent / "invocations"
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{kind}-{os.getpid()}-{uuid.uuid4().hex[:8]}").write_text("")


def _series(case) -> tuple[dict, dict, dict]:
    dt = case.time_step or 2.0e-4
    t_c1 = onset_time(case)
    stop = case.forcing_steps
    if math.isfinite(t_c1):
        stop = min(stop, int(math.ceil(1.5 * t_c1 / dt)) + case.onset.release_margin_steps)
    stop = max(stop, 2)
    step = np.arange(1, stop + 1)
    time_ = step * dt
    d, s, rho_f, g = case.particle_diameter, case.specific_gravity, case.fluid_density, case.gravity
    weight = (s - 1.0) * rho_f * g * math.pi * d**2 / 4.0
    t_d = 0.8 * t_c1 if math.isfinite(t_c1) else math.inf
    ramp = np.minimum(time_ / (t_d if math.isfinite(t_d) else 10 * time_[-1]), 3.0)
    criterion = -0.5 + 0.5 * ramp
    gamma = 0.5 + 0.2 * np.tanh(time_ / 0.05)
    u_ref = 4.0 * case.pressure_drop_ratio * time_
    tau = case.pressure_drop_ratio * s * rho_f * g * d * case.domain_height / case.domain_length * (1 - np.exp(-time_ / 0.02))
    shields = tau / ((s - 1.0) * rho_f * g * d)
    series = {name: np.zeros_like(time_, dtype=float) for name in TIME_SERIES_UNITS}
    series.update({
        "step": step.astype(float), "time": time_, "time_normalised": time_ / math.sqrt(d / g),
        "drag": weight * 0.5 * ramp, "lift": weight * 0.1 * ramp, "submerged_weight": np.full_like(time_, weight),
        "drag_normalised": 0.5 * ramp, "lift_normalised": 0.1 * ramp, "rolling_criterion": criterion,
        "rolling_criterion_equilibrium": -0.5 + 0.5 * ramp * 0.32, "gamma": gamma, "reference_velocity": u_ref,
        "reynolds": np.abs(u_ref) * d / case.kinematic_viscosity, "bed_shear_stress": tau, "shields": shields,
        "position_x": np.full_like(time_, 3.0 * d), "position_y": np.full_like(time_, 1.37 * d),
        "max_courant": u_ref * dt * case.cells_per_diameter / d,
    })
    events = {"t_D": 0.8 * t_c1, "t_D_star": 2.5 * t_c1, "t_D_torque": 0.7 * t_c1, "t_C1": t_c1, "t_C2": 1.5 * t_c1}
    assert set(events) == set(EVENT_NAMES)
    at = (lambda values: float(np.interp(t_c1, time_, values))) if math.isfinite(t_c1) else (lambda values: math.nan)
    statistics = {
        "gamma_mean": float(np.mean(gamma)), "gamma_min": float(np.min(gamma)), "gamma_max": float(np.max(gamma)),
        "gamma_at_t_D": at(gamma), "gamma_at_C1": at(gamma), "lag_C1_minus_D": t_c1 - 0.8 * t_c1,
        "ratio_D_star_over_C1": 2.5 if math.isfinite(t_c1) else math.nan,
        "onset_reference_velocity": at(u_ref), "onset_reynolds": at(np.abs(u_ref) * d / case.kinematic_viscosity),
        "onset_bed_shear_stress": at(tau), "onset_shields": at(shields),
    }
    protocol = getattr(getattr(case, "forcing", None), "protocol", None)
    if protocol is not None and protocol.value == "hold_release":
        statistics["hold_rolling_criterion_with_torque"] = HELD_MOMENT_SLOPE * (case.pressure_drop_ratio - critical_ratio(s))
    if protocol is not None and protocol.value == "hold_oscillatory":  # quasi-steady: the crest r + a decides
        crest = case.pressure_drop_ratio + case.forcing.oscillation_amplitude
        statistics["hold_rolling_criterion_with_torque"] = HELD_MOMENT_SLOPE * (crest - critical_ratio(s))
    return series, events, statistics


def _write_output(output_path, series: dict) -> Path | None:
    if output_path is None:
        return None
    import h5py

    output_path = Path(output_path)
    temporary = output_path.with_name(f".{output_path.name}.{os.getpid()}.tmp")
    with h5py.File(temporary, "w") as handle:
        for name, values in series.items():
            handle[f"time_series/{name}"] = values
    os.replace(temporary, output_path)
    return output_path


def _sleep(seconds: float, progress, total: int = 100) -> None:
    for index in range(total):
        time.sleep(seconds / total)
        if progress is not None:
            progress(index, total)


def run(case, output_path=None, progress=None):
    _marker(output_path, "start")
    series, events, statistics = _series(case)
    if progress is not None:
        progress(len(series["time"]), len(series["time"]))
    path = _write_output(output_path, series)
    _marker(output_path, "done")
    return FakeResult(series, events, statistics, path)


def run_slow(case, output_path=None, progress=None):
    _marker(output_path, "start")
    _sleep(0.4, progress, total=8)
    series, events, statistics = _series(case)
    path = _write_output(output_path, series)
    _marker(output_path, "done")
    return FakeResult(series, events, statistics, path)


def run_sleeping(case, output_path=None, progress=None):
    _marker(output_path, "start")
    _sleep(60.0, progress, total=600)
    return run(case, output_path, progress)


def run_diverging(case, output_path=None, progress=None):
    if case.pressure_drop_ratio >= 1.5:
        _marker(output_path, "start")
        raise SimulationDiverged(f"velocity not finite at step 137 (t = {137 * (case.time_step or 2e-4):.4g} s): "
                                 f"max|u|Δt/Δx = inf exceeds the limit 1")
    return run(case, output_path, progress)


class SteadinessNotReached(SimulationDiverged):
    """Stand-in with the core's class name (the service classifies failures by class name)."""


def run_not_steady(case, output_path=None, progress=None):
    """Raises SteadinessNotReached (as the core's hold_release does) when r ≥ 1.0, else ``run``."""
    if case.pressure_drop_ratio >= 1.0:
        _marker(output_path, "start")
        raise SteadinessNotReached("holding: the flow around the held grain is not steady after 40000 steps, "
                                   "t = 8 s: stress imbalance 0.05 (tolerance 0.01)")
    return run(case, output_path, progress)


def _hold_solver_flock(output_path):
    """Take an exclusive flock on <case>/solver.flock for the life of this process; if another live
    solver holds it, leave an ``overlap-*`` marker (two solvers on one case at once)."""
    import fcntl

    if output_path is None:
        return None
    descriptor = os.open(Path(output_path).parent / "solver.flock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(descriptor, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        _marker(output_path, "overlap")
    return descriptor


def run_timed(case, output_path=None, progress=None):
    """Sleeps MICS_FAKE_SECONDS (default 1 s) holding the overlap detector, then returns like ``run``."""
    descriptor = _hold_solver_flock(output_path)
    _marker(output_path, "start")
    _sleep(float(os.environ.get("MICS_FAKE_SECONDS", "1.0")), progress, total=20)
    series, events, statistics = _series(case)
    path = _write_output(output_path, series)
    _marker(output_path, "done")
    del descriptor  # closed when the process exits
    return FakeResult(series, events, statistics, path)


def run_lingering(case, output_path=None, progress=None):
    """Returns at once but leaves a stray temporary file and keeps the process alive for
    MICS_FAKE_LINGER seconds after the result is written (a case that finishes right at its timeout)."""
    import atexit

    result = run(case, output_path, progress)
    if output_path is not None:
        Path(output_path).with_name(f".{Path(output_path).name}.{os.getpid()}.tmp").write_bytes(b"partial")
    atexit.register(time.sleep, float(os.environ.get("MICS_FAKE_LINGER", "30")))
    return result


def run_then_kill_study(case, output_path=None, progress=None):
    """Like ``run``; for the case with pressure_drop_ratio == MICS_FAKE_KILL_RATIO it starts a helper
    that SIGKILLs the study (this process's parent, the worker of a ``--jobs 1`` run) as soon as the
    case's result.json exists: a real kill -9 between the last result and the table rebuild."""
    import subprocess
    import sys

    ratio = os.environ.get("MICS_FAKE_KILL_RATIO")
    if ratio is not None and output_path is not None and math.isclose(case.pressure_drop_ratio, float(ratio)):
        helper = ("import os, sys, time, signal\n"
                  "result, pid = sys.argv[1], int(sys.argv[2])\n"
                  "deadline = time.monotonic() + 30\n"
                  "while not os.path.exists(result) and time.monotonic() < deadline: time.sleep(0.0005)\n"
                  "os.kill(pid, signal.SIGKILL)\n")
        subprocess.Popen([sys.executable, "-c", helper, str(Path(output_path).with_name("result.json")), str(os.getppid())],
                         start_new_session=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return run(case, output_path, progress)


def markers(case_dir: Path, kind: str) -> int:
    folder = Path(case_dir) / "invocations"
    return len(list(folder.glob(f"{kind}-*"))) if folder.exists() else 0


# ---------------------------------------------------------------------------------------------- tests of the fake


def test_fake_honours_the_solver_contract(tmp_path):
    from mics_core.cases.incipient_motion import IncipientMotionCase

    case = IncipientMotionCase(forcing_steps=500)
    result = run(case, tmp_path / "result.h5")
    assert set(result.time_series) == set(TIME_SERIES_UNITS)
    assert set(result.events) == set(EVENT_NAMES)
    assert result.output_path.exists() and markers(tmp_path, "done") == 1
    lengths = {len(values) for values in result.time_series.values()}
    assert len(lengths) == 1
    assert result.events["t_C1"] == onset_time(case)


def test_fake_onset_time_decreases_with_pressure_drop_ratio():
    from mics_core.cases.incipient_motion import IncipientMotionCase

    times = [onset_time(IncipientMotionCase(pressure_drop_ratio=r)) for r in (0.6, 0.8, 1.0, 1.5)]
    assert all(a > b for a, b in zip(times, times[1:]))
    assert math.isnan(onset_time(IncipientMotionCase(pressure_drop_ratio=0.3)))
