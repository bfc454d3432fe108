"""Case types of the study service: one :class:`CaseType` entry per core case, registered here.

An entry bundles everything the service needs to know about one kind of core run:

* ``model`` — the pydantic spec model of a case (``to_core()`` gives the core's frozen dataclass), with
  ``problems`` (the service's physical cross-field checks), ``size`` (cells and steps before anything is
  allocated) and ``core_setup`` (the core's ``build``, for its own geometry and viscous-bound checks);
* ``solver`` (default import reference ``module:function``) and ``run``, which calls it with the uniform
  progress contract ``progress(phase, step, total)`` (the adaptation to the solver's own callback lives in
  the entry) and, where the solver writes one, the HDF5 output path;
* ``record`` — the result-to-record adapter: the fields of ``result.json`` (``events``, ``statistics``,
  optionally ``derived``) and the time series (name → array; units in ``time_series_units``);
* ``primary_table`` / ``primary_frame`` (one row per case), ``time_series_frame`` and ``extra_tables``
  — the tables of a study;
* ``figures`` — the study figures drawn by ``mics-study report``.

:mod:`mics_study.spec`, :mod:`mics_study.runner`, :mod:`mics_study.tables`, :mod:`mics_study.report` and
:mod:`mics_study.cli` only iterate this registry. **Adding a case type** is one new module in
:mod:`mics_study.case_types` that defines ``CASE_TYPE = CaseType(...)`` and one line in
:data:`CASE_TYPES` below.
"""

from __future__ import annotations

from pydantic import BaseModel

from .case_types import fixed_cylinder, incipient_motion, scene, settling_disc, walled_channel
from .case_types.base import CaseType, Progress, ReportContext  # noqa: F401 - re-exported

CASE_TYPES: dict[str, CaseType] = {entry.name: entry for entry in (
    incipient_motion.CASE_TYPE,
    fixed_cylinder.CASE_TYPE,
    settling_disc.CASE_TYPE,
    walled_channel.CASE_TYPE,
    scene.CASE_TYPE,
)}
"""Case type name → its entry (the order is the order of help texts and of the study schema's union)."""

DEFAULT_CASE_TYPE = "incipient_motion"
"""The case type of a study that names none."""


class UnknownCaseType(ValueError):
    """A case type name that is not registered."""


def case_type(name: str) -> CaseType:
    """The entry of a registered case type; raises :class:`UnknownCaseType` naming the known ones."""
    try:
        return CASE_TYPES[name]
    except (KeyError, TypeError):
        raise UnknownCaseType(f"unknown case type {name!r}; known: {', '.join(CASE_TYPES)}") from None


def case_type_of(case: BaseModel) -> CaseType:
    """The entry whose spec model ``case`` is an instance of."""
    for entry in CASE_TYPES.values():
        if type(case) is entry.model:
            return entry
    raise UnknownCaseType(f"{type(case).__name__} is not the spec model of a registered case type")


def case_type_names() -> tuple[str, ...]:
    return tuple(CASE_TYPES)


def describe_case_types() -> str:
    """'name' (summary), … — for help texts and schema descriptions."""
    return ", ".join(f"'{entry.name}' ({entry.summary})" for entry in CASE_TYPES.values())
