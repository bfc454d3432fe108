"""Study-level figures (matplotlib, Agg) from a study's tables; per-run figures live in figures.py.

Written to ``<study>/figures/`` as PNG, with ``figures.json`` listing them. Which figures a study gets
is its case type's (``CaseType.figures`` in :mod:`mics_study.registry`; each case-type module's
docstring lists them):

* ``incipient_motion`` — ``onset_time.png`` (t_C1/√(d/g) against the pressure-drop ratio, t_D and t_D*
  dashed), ``critical_shields.png`` (Shields number at onset against D_gr, next to the
  Soulsby–Whitehouse curve θ_cr = 0.30/(1 + 1.2 D_gr) + 0.055[1 − exp(−0.020 D_gr)]; 2D discs are not
  expected to match natural sand), ``gamma.png`` (γ = F_D*/F_D before onset), ``convergence.png``
  (t_C1 against 1/N with the Richardson extrapolation, where resolution is swept);
* ``fixed_cylinder`` — ``drag_coefficient.png`` (C_d against Re, log–log, with the White (1991) fit
  ± 20 %, Dennis & Chang (1970) and Fornberg (1980)), ``strouhal.png`` (St against Re with Williamson's
  (1988) fit, when a run shed vortices), ``drag_history.png`` (C_d(t) over its window mean);
* ``settling_disc`` — ``settling_reynolds.png``, ``settling_maximum.png``;
* ``walled_channel`` — ``channel_benchmark.png``.

The tables are rebuilt first if missing.
"""

from __future__ import annotations

import json
from pathlib import Path

from . import registry
from .case_types.base import ReportContext, group_label as _group_label, groups as _groups  # noqa: F401 - re-exported
from .files import atomic_write_bytes
from .tables import TABLES_DIRECTORY, TablesError, build_tables, read_plan, read_table

FIGURES_DIRECTORY = "figures"


def _read(tables: Path, name: str):
    parquet = tables / f"{name}.parquet"
    return read_table(parquet) if parquet.exists() else read_table(tables / f"{name}.csv")


def make_report(study_directory: str | Path) -> list[Path]:
    """Draw the study figures of the study's case type; returns the files written."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    study_directory = Path(study_directory)
    tables = study_directory / TABLES_DIRECTORY
    plan = read_plan(study_directory)  # TablesError if unreadable: the case type comes from it
    try:
        entry = registry.case_type(plan.get("case_type", registry.DEFAULT_CASE_TYPE))
    except registry.UnknownCaseType as error:
        raise TablesError(f"{study_directory / 'plan.json'}: {error}") from None
    if not (tables / f"{entry.primary_table}.units.json").exists():
        build_tables(study_directory)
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

    entry.figures(ReportContext(tables=tables, plan=plan, read=lambda name: _read(tables, name), save=save, plt=plt))
    index = {"figures": [path.name for path in written], "study": plan.get("study")}
    atomic_write_bytes(output / "figures.json", json.dumps(index, indent=2).encode())
    return written
