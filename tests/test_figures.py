"""Figures 4–6 are produced (non-empty PNG) from synthetic data and from a stored run."""

import numpy as np
import pytest

from mics_core.cases import incipient_diagnostics as dg
from mics_core import io
from mics_core.cases.incipient_motion import TIME_SERIES_UNITS, IncipientMotionCase
from mics_core.grid import Grid
from mics_study import figures

PNG = b"\x89PNG\r\n\x1a\n"
D, G = 0.01, 9.8


def _series(n=200):
    unit = np.sqrt(D / G)
    t = np.linspace(0.0, 0.4, n)
    series = {name: np.zeros(n) for name in TIME_SERIES_UNITS}
    series["step"] = np.arange(n)
    series["time"] = t
    series["time_normalised"] = t / unit
    series["submerged_weight"] = np.full(n, dg.submerged_weight(D, 2500.0, 1000.0, G))
    series["drag_normalised"] = 2.0 * t / 0.4
    series["lift_normalised"] = 0.3 * t / 0.4
    alpha = np.pi / 6
    series["rolling_criterion"] = dg.rolling_criterion(series["drag_normalised"], series["lift_normalised"], 1.0, alpha)
    series["rolling_criterion_equilibrium"] = dg.rolling_criterion(0.5 * series["drag_normalised"], series["lift_normalised"], 1.0, alpha)
    series["gamma"] = dg.drag_ratio(0.5 * series["drag_normalised"], series["drag_normalised"], 1.0)
    return series


def _snapshot():
    grid = Grid(48, 40, 6 * D, 5 * D)
    x, y = grid.centre_mesh()
    u = 0.3 * y / grid.length_y
    v = 0.02 * np.sin(2 * np.pi * x / grid.length_x)
    omega = 0.02 * 2 * np.pi / grid.length_x * np.cos(2 * np.pi * x / grid.length_x) - 0.3 / grid.length_y + 5 * np.sin(
        2 * np.pi * y / grid.length_y
    )
    bed = [[(i + 0.5) * D, 0.5 * D] for i in range(6)]
    mobile = [[3 * D, 0.5 * D + np.sqrt(3) / 2 * D]]
    return {
        "x": grid.centres(0),
        "y": grid.centres(1),
        "velocity_x": u,
        "velocity_y": v,
        "vorticity": omega,
        "particle_position": np.array(bed + mobile),
        "particle_diameter": np.full(7, D),
        "time": 0.1,
    }, grid


def _is_png(path):
    data = path.read_bytes()
    return len(data) > 1000 and data[:8] == PNG


def test_figures_4_to_6_from_synthetic_data(tmp_path):
    series = _series()
    events = {"t_D": 0.1, "t_D_star": 0.3, "t_D_torque": 0.09, "t_C1": 0.12, "t_C2": 0.25}
    snapshot, _ = _snapshot()
    p4 = figures.figure_4(snapshot, tmp_path / "f4.png", diameter=D, gravity=G, vector_stride=2)
    p5 = figures.figure_5(series, events, tmp_path / "f5.png")
    p6 = figures.figure_6(series, events, tmp_path / "f6.png")
    for path in (p4, p5, p6):
        assert _is_png(path)


def test_make_figures_from_stored_run(tmp_path):
    snapshot, grid = _snapshot()
    series = _series()
    events = {"t_D": 0.1, "t_D_star": float("nan"), "t_D_torque": 0.09, "t_C1": 0.12, "t_C2": float("nan")}
    fields = {name: snapshot.get(name, np.zeros(grid.shape)) for name in io.SNAPSHOT_FIELDS}
    with io.RunWriter(tmp_path / "run.h5", IncipientMotionCase(), grid=grid, particle_diameters=np.full(7, D),
                      units=TIME_SERIES_UNITS) as out:
        out.append_snapshot(0.1, 500, fields, particle_positions=snapshot["particle_position"])
        out.write_time_series(series)
        out.write_events(events)
    paths = figures.make_figures(io.read_run(tmp_path / "run.h5"), tmp_path / "figs")
    assert [p.name for p in paths] == ["figure_4.png", "figure_5.png", "figure_6.png"]
    assert all(_is_png(p) for p in paths)


def test_time_unit_required_when_not_inferable(tmp_path):
    series = _series()
    series["time_normalised"] = np.zeros_like(series["time"])
    with pytest.raises(ValueError, match="time_unit"):
        figures.figure_5(series, None, tmp_path / "x.png")
