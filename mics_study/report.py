"""Study-level figures (matplotlib, Agg) from a study's tables; per-run figures live in figures.py.

Written to ``<study>/figures/`` as PNG:

* ``onset_time.png`` — normalised onset time t_C1/√(d/g) against the pressure-drop ratio
  r = ΔP/(ρ_s g d), one line per group of the other swept parameters (with t_D and t_D* dashed);
* ``critical_shields.png`` — Shields number at onset θ = τ_b/((σ − ρ_f) g d) against the
  dimensionless grain size D_gr, next to the Soulsby–Whitehouse curve
  θ_cr = 0.30/(1 + 1.2 D_gr) + 0.055[1 − exp(−0.020 D_gr)] (2D discs are not expected to match
  natural sand; the comparison is the one a sediment researcher makes first);
* ``gamma.png`` — γ = F_D*/F_D before onset (mean with min–max bars) against the ratio;
* ``convergence.png`` — t_C1 against 1/N with the Richardson extrapolation, where resolution is swept.

The tables are rebuilt first if missing.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .extract import soulsby_whitehouse
from .tables import TABLES_DIRECTORY, build_tables, read_table

FIGURES_DIRECTORY = "figures"


def _group_label(row, keys) -> str:
    return ", ".join(f"{key}={row[key]:.4g}" if isinstance(row[key], float) else f"{key}={row[key]}" for key in keys) or "base case"


def _groups(frame, keys):
    if not keys:
        return [("base case", frame)]
    return [(_group_label(group.iloc[0], keys), group) for _, group in frame.groupby(keys, sort=True)]


def make_report(study_directory: str | Path) -> list[Path]:
    """Draw the study figures; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .runner import atomic_write_bytes, read_json

    study_directory = Path(study_directory)
    tables = study_directory / TABLES_DIRECTORY
    if not (tables / "summary.units.json").exists():
        build_tables(study_directory)
    summary = read_table(tables / "summary.parquet") if (tables / "summary.parquet").exists() else read_table(tables / "summary.csv")
    plan = read_json(study_directory / "plan.json") or {}
    swept = [path for path in plan.get("swept", []) if path != "pressure_drop_ratio"]
    done = summary[summary["status"] == "done"].sort_values("pressure_drop_ratio")
    output = study_directory / FIGURES_DIRECTORY
    written: list[Path] = []

    def save(figure, name: str) -> None:
        import io

        buffer = io.BytesIO()
        figure.savefig(buffer, format="png", dpi=120, bbox_inches="tight")
        plt.close(figure)
        path = output / name
        atomic_write_bytes(path, buffer.getvalue())
        written.append(path)

    def empty(axis, text: str = "no finished case with rolling onset") -> None:
        axis.text(0.5, 0.5, text, transform=axis.transAxes, ha="center", va="center", color="0.4")

    # Onset time against the pressure-drop ratio.
    figure, axis = plt.subplots(figsize=(6.4, 4.4))
    plotted = False
    for label, group in _groups(done, swept):
        rolled = group[group["rolling_onset_reached"]]
        if len(rolled):
            line, = axis.plot(rolled["pressure_drop_ratio"], rolled["t_C1_normalised"], "o-", label=f"C1: {label}")
            axis.plot(rolled["pressure_drop_ratio"], rolled["t_D_normalised"], "--", color=line.get_color(), alpha=0.6)
            axis.plot(rolled["pressure_drop_ratio"], rolled["t_D_star_normalised"], ":", color=line.get_color(), alpha=0.6)
            plotted = True
    if plotted:
        axis.plot([], [], "k--", alpha=0.6, label="t_D (dashed)")
        axis.plot([], [], "k:", alpha=0.6, label="t_D* (dotted)")
        axis.legend(fontsize=7)
    else:
        empty(axis)
    axis.set_xlabel("pressure-drop ratio ΔP/(ρ_s g d) [1]")
    axis.set_ylabel("onset time t/√(d/g) [1]")
    axis.set_title("Rolling onset C1 against the forcing")
    save(figure, "onset_time.png")

    # Critical Shields number against the Soulsby–Whitehouse curve.
    figure, axis = plt.subplots(figsize=(6.4, 4.4))
    grain = np.logspace(-1, 3, 200)
    axis.loglog(grain, soulsby_whitehouse(grain), "k-", label="Soulsby & Whitehouse (1997)")
    threshold_path = tables / "threshold.parquet"
    points = None
    if threshold_path.exists():
        threshold = read_table(threshold_path)
        points = threshold[np.isfinite(threshold["onset_shields_at_threshold"].to_numpy(float))]
        if len(points):
            axis.loglog(points["dimensionless_grain_size_at_threshold"], points["onset_shields_at_threshold"], "s", color="C3",
                        label="this study: θ at onset, smallest ratio with C1")
    rolled = done[done["rolling_onset_reached"]]
    if len(rolled):
        axis.loglog(rolled["dimensionless_grain_size"], rolled["onset_shields"], ".", color="C0", alpha=0.5, label="θ at onset, every case with C1")
    axis.set_xlabel("dimensionless grain size D_gr = d[g(s−1)/ν²]^(1/3) [1]")
    axis.set_ylabel("Shields number θ [1]")
    axis.legend(fontsize=7)
    axis.set_title("Critical Shields number")
    save(figure, "critical_shields.png")

    # γ statistics.
    figure, axis = plt.subplots(figsize=(6.4, 4.4))
    plotted = False
    for label, group in _groups(done, swept):
        mean = group["gamma_mean"].to_numpy(float)
        if np.isfinite(mean).any():
            low = mean - group["gamma_min"].to_numpy(float)
            high = group["gamma_max"].to_numpy(float) - mean
            axis.errorbar(group["pressure_drop_ratio"], mean, yerr=[low, high], fmt="o-", capsize=3, label=label)
            plotted = True
    if plotted:
        axis.axhline(1.0, color="0.5", lw=0.8)
        axis.legend(fontsize=7)
    else:
        empty(axis, "no γ statistics")
    axis.set_xlabel("pressure-drop ratio ΔP/(ρ_s g d) [1]")
    axis.set_ylabel("γ = F_D*/F_D before onset [1] (mean, min–max)")
    axis.set_title("Equilibrium drag over computed drag")
    save(figure, "gamma.png")

    # Grid convergence of C1.
    convergence_path = tables / "convergence.parquet"
    if convergence_path.exists():
        convergence = read_table(convergence_path)
        rows = convergence[convergence["quantity"] == "t_C1"]
        if len(rows):
            figure, axis = plt.subplots(figsize=(6.4, 4.4))
            keys = [key for key in plan.get("swept", []) if key != "cells_per_diameter"]
            for _, row in rows.iterrows():
                h = 1.0 / np.array([row["resolution_fine"], row["resolution_medium"], row["resolution_coarse"]])
                values = [row["value_fine"], row["value_medium"], row["value_coarse"]]
                line, = axis.plot(h, values, "o-", label=f"{_group_label(row, keys)} ({row['convergence']})")
                if np.isfinite(row["extrapolated"]):
                    axis.plot([0.0], [row["extrapolated"]], "*", color=line.get_color(), ms=10)
            axis.set_xlim(left=0.0)
            axis.set_xlabel("1/N, N = cells per diameter [1]")
            axis.set_ylabel("t_C1 [s] (star: Richardson extrapolation)")
            axis.legend(fontsize=6)
            axis.set_title("Grid convergence of the rolling onset")
            save(figure, "convergence.png")

    index = {"figures": [path.name for path in written], "study": plan.get("study")}
    atomic_write_bytes(output / "figures.json", json.dumps(index, indent=2).encode())
    return written
