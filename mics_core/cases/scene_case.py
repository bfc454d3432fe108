"""A user's own scene run for a given duration: the generic case behind ``case_type: scene`` (docs/method.md §8c).

:class:`SceneCase` is a :class:`~mics_core.scene.Scene` plus how long to run it and what to record. :func:`run`
steps it with the coupled run loop and records, every ``record_interval`` steps, the generic per-particle row of
:func:`mics_core.coupled_simulation.particle_row` (centre, velocity, angular velocity, fluid force and torque of
each disc) and the scheduled boundary data (ΔP_x, ΔP_y). With ``output_path`` the run is written atomically to an
HDF5 file (+ CSV; + XDMF with field snapshots every ``snapshot_interval`` steps) by :class:`mics_core.io.RunWriter`.

Statistics per disc k: ``final_x_k``, ``final_y_k`` [m], ``displacement_k`` [m] (distance from the start),
``maximum_speed_k`` [m/s]; ``release_time`` [s] (NaN if nothing was held). Everything SI.
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from ..coupled_simulation import CoupledSimulation, Recorder, SnapshotRecorder, particle_row, particle_row_units
from ..particles import volume_fraction
from ..scene import Scene

Progress = Callable[[str, int, int], None]

EVENT_NAMES: tuple[str, ...] = ("release_time",)
"""Event times [s] of a scene run (NaN when the event did not happen)."""


@dataclass(frozen=True, eq=False)
class SceneCase:
    """A scene and its run: ``duration`` [s], a time-series row every ``record_interval`` steps, field snapshots
    every ``snapshot_interval`` steps (0 = none), ``config`` (what the output file stores as the run's
    configuration; default a summary of the scene)."""

    scene: Scene
    duration: float
    record_interval: int = 1
    snapshot_interval: int = 0
    config: Mapping | None = None

    def __post_init__(self) -> None:
        if not (self.duration > 0.0 and math.isfinite(self.duration)):
            raise ValueError(f"duration must be positive and finite, got {self.duration} s")
        if self.record_interval < 1:
            raise ValueError(f"record_interval must be ≥ 1 step, got {self.record_interval}")
        if self.snapshot_interval < 0:
            raise ValueError(f"snapshot_interval must be ≥ 0 steps, got {self.snapshot_interval}")

    @property
    def steps(self) -> int:
        """⌈duration/Δt⌉."""
        return max(1, math.ceil(self.duration / self.scene.settings.time_step - 1e-9))


@dataclass
class SceneResult:
    """time_series : one row per recorded step (row 0 = the initial state), units in ``units``. events, statistics :
    named numbers (module docstring). output_path : the HDF5 file or None. simulation : the finished run, for
    inspection. wall_time [s] of the step loop."""

    case: SceneCase
    time_series: dict
    units: dict
    events: dict
    statistics: dict
    output_path: Path | None
    simulation: CoupledSimulation
    wall_time: float


def time_series_units(particle_count: int) -> dict[str, str]:
    """Units of a scene run's time series for ``particle_count`` discs."""
    return {**particle_row_units(particle_count), "pressure_drop_x": "Pa", "pressure_drop_y": "Pa"}


def _row(simulation: CoupledSimulation, report) -> dict:
    row = particle_row(simulation, report)
    drop = simulation.boundaries_at(simulation.state.time).pressure_drop
    row["pressure_drop_x"], row["pressure_drop_y"] = drop
    return row


def _snapshot_fields(simulation: CoupledSimulation) -> dict:
    from .incipient_diagnostics import vorticity

    grid, state = simulation.grid, simulation.state
    velocity = grid.interior(state.velocity)
    return {"velocity_x": velocity[0].copy(), "velocity_y": velocity[1].copy(), "pressure": grid.interior(state.pressure).copy(),
            "vorticity": vorticity(state.velocity, grid), "volume_fraction": volume_fraction(simulation.workspace.coverage)}


def _statistics(series: dict, count: int, events: dict) -> dict:
    statistics = {"release_time": events.get("release_time", math.nan)}
    for k in range(count):
        x, y = series[f"x_{k}"], series[f"y_{k}"]
        statistics[f"final_x_{k}"] = float(x[-1])
        statistics[f"final_y_{k}"] = float(y[-1])
        statistics[f"displacement_{k}"] = float(math.hypot(x[-1] - x[0], y[-1] - y[0]))
        statistics[f"maximum_speed_{k}"] = float(np.hypot(series[f"u_{k}"], series[f"v_{k}"]).max())
    return statistics


def default_config(case: SceneCase) -> dict:
    """A JSON-able summary of the scene (grid, sides, fluid, discs, Δt, duration) for the output file."""
    scene = case.scene
    grid = scene.grid
    sides = {edge: {"kind": getattr(scene.boundaries, edge).kind.value, "wall_velocity": getattr(scene.boundaries, edge).wall_velocity,
                    "inlet_velocity": getattr(scene.boundaries, edge).inlet_velocity}
             for edge in ("x_low", "x_high", "y_low", "y_high")}
    return {"grid": [grid.nx, grid.ny, grid.length_x, grid.length_y], "sides": sides,
            "fluid": [scene.fluid.density, scene.fluid.kinematic_viscosity, list(scene.fluid.gravity)],
            "discs": [[*d.position, d.diameter, d.density, d.motion.value] for d in scene.particles],
            "time_step": scene.settings.time_step, "duration": case.duration, "coupling_scheme": scene.coupling_scheme.value}


def run(case: SceneCase, output_path: str | Path | None = None, progress: Progress | None = None) -> SceneResult:
    """Run ``case`` (guards of the coupled run loop on every step) and return its :class:`SceneResult`."""
    simulation = CoupledSimulation(case.scene)
    count = simulation.particles.count
    units = time_series_units(count)
    recorder = Recorder(_row)
    recorder.record(simulation, None)
    simulation.add_observer(lambda sim, report: recorder.record(sim, report) if sim.state.step % case.record_interval == 0 else None)
    writer = None
    if output_path is not None:
        from ..io import RunWriter

        output_path = Path(output_path)
        output_path.parent.mkdir(parents=True, exist_ok=True)
        writer = RunWriter(output_path, dict(case.config) if case.config is not None else default_config(case),
                           grid=case.scene.grid if case.snapshot_interval > 0 else None, units=units,
                           particle_diameters=simulation.particles.diameter, event_names=EVENT_NAMES)
    try:
        if writer is not None and case.snapshot_interval > 0:
            snapshots = SnapshotRecorder(writer, case.snapshot_interval, _snapshot_fields)
            snapshots.take(simulation)
            simulation.add_observer(snapshots)
        start = _time.perf_counter()
        simulation.run(steps=case.steps, progress=progress, phase="scene")
        wall = _time.perf_counter() - start
        series = recorder.as_arrays()
        series["step"] = series["step"].astype(np.int64)
        events = {"release_time": simulation.events.get("release", math.nan)}
        statistics = _statistics(series, count, events)
        if writer is not None:
            writer.finish(series, events, statistics)
    except BaseException:
        if writer is not None:
            writer.abort()
        raise
    return SceneResult(case, series, units, events, statistics, output_path, simulation, wall)
