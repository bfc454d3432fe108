"""Tables: schema and dtypes, units recorded (sidecar + Parquet metadata), Parquet == CSV; extract formulas."""

from __future__ import annotations

import json
import math
import textwrap

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest
from typer.testing import CliRunner

from mics_core.cases.incipient_motion import TIME_SERIES_UNITS
from mics_study import extract
from mics_study.cli import app
from mics_study.tables import read_table, read_units

from test_study_support import fake_reference

cli = CliRunner()

STUDY = """
name: tables
case:
  forcing_steps: 400
sweep:
  axes:
    - path: pressure_drop_ratio
      values: [0.3, 0.8, 1.2]
    - path: cells_per_diameter
      values: [8, 10, 12]
    - path: contact.friction
      values: [0.5]
execution: {{jobs: 1, isolation: inline}}
output: {{directory: {directory}}}
"""


@pytest.fixture(scope="module")
def study_directory(tmp_path_factory):
    root = tmp_path_factory.mktemp("tables")
    spec = root / "tables.yaml"
    spec.write_text(textwrap.dedent(STUDY.format(directory=root / "run")))
    result = cli.invoke(app, ["run", str(spec), "--no-progress", "--solver", f"incipient_motion={fake_reference()}"])
    assert result.exit_code == 0, result.output
    return root / "run"


def test_summary_schema_and_dtypes(study_directory):
    summary = read_table(study_directory / "tables" / "summary.parquet")
    raw = pd.read_parquet(study_directory / "tables" / "summary.parquet")
    assert len(summary) == 9
    expected = {"case_id": "string", "status": "string", "attempts": "int64", "code_version": "string", "code_commit": "string",
                "pressure_drop_ratio": "float64", "cells_per_diameter": "int64", "contact.friction": "float64",
                "contact.substeps": "Int64", "gravity_placement": "string", "time_step": "float64",
                "galileo": "float64", "dimensionless_grain_size": "float64", "shields_critical_soulsby_whitehouse": "float64",
                "t_C1": "float64", "t_C1_normalised": "float64", "t_D_star": "float64", "gamma_mean": "float64",
                "onset_shields": "float64", "onset_reynolds": "float64", "rolling_onset_reached": "bool"}
    for name, dtype in expected.items():
        assert str(raw[name].dtype) == dtype, name
    assert set(summary["status"]) == {"done"} and summary["case_id"].str.len().eq(16).all()
    # Fake: no onset below its critical ratio 0.4, onset otherwise; D* columns named unambiguously.
    assert not summary.loc[summary["pressure_drop_ratio"] == 0.3, "rolling_onset_reached"].any()
    assert summary.loc[summary["pressure_drop_ratio"] > 0.4, "rolling_onset_reached"].all()
    onset = summary[summary["pressure_drop_ratio"] == 1.2]  # cases with an onset, one per grid
    assert len(onset) == 3
    for row in onset.itertuples():
        assert math.isfinite(row.t_C1) and row.t_C1 > 0.0
        assert row.t_C1_normalised == pytest.approx(row.t_C1 / math.sqrt(row.particle_diameter / row.gravity), rel=1e-12)
    assert summary.loc[summary["pressure_drop_ratio"] == 0.3, "t_C1"].isna().all()  # no onset: NaN, not 0
    grain = 0.01 * (9.8 * 1.5 / 1e-12) ** (1 / 3)
    assert summary["dimensionless_grain_size"].iloc[0] == pytest.approx(grain)
    assert summary["galileo"].iloc[0] == pytest.approx(math.sqrt(1.5 * 9.8 * 0.01**3) / 1e-6)


def test_units_are_recorded_in_the_sidecar_and_in_parquet_metadata(study_directory):
    path = study_directory / "tables" / "summary.parquet"
    units = read_units(path)
    assert units["particle_diameter"] == "m" and units["t_C1"] == "s" and units["onset_bed_shear_stress"] == "Pa"
    assert units["t_C1_normalised"] == "1" and units["kinematic_viscosity"] == "m²/s"
    schema = pq.read_schema(path)
    assert json.loads(schema.metadata[b"mics.units"])["t_C1"] == "s"
    assert schema.field("particle_diameter").metadata[b"unit"] == b"m"
    series_units = read_units(study_directory / "tables" / "time_series.parquet")
    assert series_units["time"] == "s"


def test_parquet_and_csv_twins_are_equal(study_directory):
    for table in ("summary", "time_series", "onset", "threshold", "convergence"):
        parquet = read_table(study_directory / "tables" / f"{table}.parquet")
        csv = read_table(study_directory / "tables" / f"{table}.csv")
        pd.testing.assert_frame_equal(parquet, csv, check_exact=True)


def test_time_series_long_format(study_directory):
    series = read_table(study_directory / "tables" / "time_series.parquet")
    assert list(series.columns) == ["case_id", "step", "time", "variable", "value", "unit"]
    assert set(series["variable"]) == set(TIME_SERIES_UNITS) - {"step", "time"}
    drag = series[series["variable"] == "drag"]
    assert set(drag["unit"]) == {"N/m"}
    assert not series.duplicated(["case_id", "step", "variable"]).any()


def test_threshold_and_convergence_tables(study_directory):
    threshold = read_table(study_directory / "tables" / "threshold.parquet")
    # groups: (cells_per_diameter, contact.friction) → 3 groups, bracket [0.3, 0.8] from the sweep
    assert len(threshold) == 3
    assert (threshold["ratio_without_onset_max"] == 0.3).all() and (threshold["ratio_with_onset_min"] == 0.8).all()
    assert np.allclose(threshold["shields_critical_soulsby_whitehouse_at_threshold"], extract.soulsby_whitehouse(threshold["dimensionless_grain_size_at_threshold"]))
    convergence = read_table(study_directory / "tables" / "convergence.parquet")
    t_c1 = convergence[(convergence["quantity"] == "t_C1") & (convergence["pressure_drop_ratio"] == 0.8)].iloc[0]
    # The fake's t_C1 = A(1 + 2/N)/(r − r0): first order, extrapolates to A/(r − r0).
    assert t_c1["convergence"] == "monotone"
    assert t_c1["observed_order"] == pytest.approx(1.0, abs=1e-6)
    assert t_c1["extrapolated"] == pytest.approx(0.02 / (0.8 - 0.4), rel=1e-6)
    no_onset = convergence[(convergence["quantity"] == "t_C1") & (convergence["pressure_drop_ratio"] == 0.3)].iloc[0]
    assert no_onset["convergence"] == "incomplete"


def test_grid_convergence_formulas():
    # φ = 1 + h², h = 1/N: observed order 2, exact extrapolation, GCI by Roache's formula.
    n = np.array([40.0, 20.0, 10.0])
    phi = 1.0 + (1.0 / n) ** 2
    estimate = extract.grid_convergence(n, phi)
    assert estimate["convergence"] == "monotone"
    assert estimate["observed_order"] == pytest.approx(2.0, rel=1e-9)
    assert estimate["extrapolated"] == pytest.approx(1.0, rel=1e-12)
    assert estimate["gci_fine"] == pytest.approx(1.25 * abs((phi[1] - phi[0]) / phi[0]) / (2.0**2 - 1.0))
    # Non-uniform refinement ratios use the iterated order equation; only the three finest count.
    n = np.array([8.0, 12.0, 16.0, 24.0])
    estimate = extract.grid_convergence(n, 2.0 + 3.0 / n**1.5)
    assert estimate["observed_order"] == pytest.approx(1.5, rel=1e-6)
    assert estimate["resolution_coarse"] == 12.0
    oscillatory = extract.grid_convergence([8, 16, 32], [1.0, 1.2, 1.1])
    assert oscillatory["convergence"] == "oscillatory" and math.isnan(oscillatory["gci_fine"])
    assert oscillatory["oscillation_half_range"] == pytest.approx(0.1, rel=1e-12)
    assert extract.grid_convergence([8, 16, 32], [1.0, 1.1, 1.3])["convergence"] == "divergent"
    assert extract.grid_convergence([8, 16], [1.0, 1.1])["convergence"] == "insufficient"


def test_grid_convergence_with_unequal_ratios_first_order_is_convergent_not_divergent():
    # φ = 5 + 2/N on 12, 16, 24: ε21 = ε32 exactly, yet this is first-order convergence.
    n = np.array([12.0, 16.0, 24.0])
    estimate = extract.grid_convergence(n, 5.0 + 2.0 / n)
    assert estimate["convergence"] == "monotone"
    assert estimate["observed_order"] == pytest.approx(1.0, rel=1e-9)
    assert estimate["extrapolated"] == pytest.approx(5.0, rel=1e-12)
    # a difference that really grows on refinement (order ≤ 0) is divergent
    assert extract.grid_convergence(n, [5.0, 5.1, 5.3])["convergence"] == "divergent"
    # φ = 1 + N^(-p) recovers p for several orders with unequal ratios
    for p in (0.5, 1.0, 2.0, 3.0):
        assert extract.grid_convergence(n, 1.0 + n**-p)["observed_order"] == pytest.approx(p, rel=1e-8)


def test_grid_convergence_caps_the_gci_order_at_the_formal_order():
    n = np.array([10.0, 20.0, 40.0])
    phi = 1.0 + (1.0 / n) ** 3  # observed order 3
    capped = extract.grid_convergence(n, phi, formal_order=1.0)
    assert capped["observed_order"] == pytest.approx(3.0, rel=1e-9)
    assert capped["gci_order"] == 1.0
    assert capped["gci_fine"] == pytest.approx(1.25 * abs((phi[1] - phi[2]) / phi[2]) / (2.0 - 1.0))  # fine = N 40
    assert extract.grid_convergence(n, phi)["gci_order"] == pytest.approx(3.0, rel=1e-9)


def test_soulsby_whitehouse_and_crossings():
    assert extract.soulsby_whitehouse(10.0) == pytest.approx(0.30 / 13.0 + 0.055 * (1 - math.exp(-0.2)))
    time = np.linspace(0.0, 1.0, 11)
    assert extract.first_upward_crossing(time, time - 0.35) == pytest.approx(0.35)
    assert math.isnan(extract.first_upward_crossing(time, -1 - time))


def test_derived_groups_of_a_case_the_core_now_refuses_still_tabulate():
    """A study folder made before s ≤ 1 was refused may hold such a (failed) case: its row is still built."""
    from mics_study.extract import derived_groups

    groups = derived_groups(dict(particle_diameter=0.01, specific_gravity=1.0, fluid_density=1000.0,
                                 kinematic_viscosity=1e-6, gravity=9.8, pressure_drop_ratio=1.0, cells_per_diameter=8))
    assert groups["pressure_drop"] == pytest.approx(98.0)
