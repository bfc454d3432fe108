"""Bad input to the core's Python API is refused where it is given, naming the field and the reason.

Found by a new user's probe of the API: enum settings given as strings (``gravity_placement="grid"``) matched no
branch of the solver and silently ran other physics; the incipient-motion case accepted negative sizes, a floating
grain and zero steps; overlapping discs were accepted and blew up at step 1 with a pressure-solver message; an output
file of a scene run could not be written.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
from enum import Enum

import pytest

from mics_core.boundary import BoundaryConditions, Side
from mics_core.coupled_simulation import CoupledSimulation
from mics_core.grid import Grid
from mics_core.parameters import FluidProperties, GravityPlacement, SolverSettings, _enum_fields
from mics_core.scene import Disc, Scene

MODULES = ("mics_core.parameters", "mics_core.boundary", "mics_core.scene", "mics_core.rigid_constraint",
           "mics_core.cases.incipient_motion", "mics_core.cases.fixed_cylinder", "mics_core.cases.settling_disc",
           "mics_core.cases.settling_frames", "mics_core.cases.accelerated_disc")

REQUIRED = {"SolverSettings": {"time_step": 1e-3}, "Side": {"kind": "periodic"},
            "Disc": {"position": (0.0, 0.0), "diameter": 0.01, "density": 2500.0},
            "Scene": {"grid": Grid(8, 8, 0.01, 0.01), "boundaries": BoundaryConditions.fully_periodic(),
                      "fluid": FluidProperties(), "settings": SolverSettings(time_step=1e-3)}}


def settings_classes():
    """Every dataclass of the core's settings and case modules that has an Enum field."""
    found = {}
    for name in MODULES:
        for _, cls in inspect.getmembers(importlib.import_module(name), inspect.isclass):
            if dataclasses.is_dataclass(cls) and cls.__module__.startswith("mics_core") and _enum_fields(cls):
                found[cls.__qualname__] = cls
    return [found[key] for key in sorted(found)]


def test_the_search_finds_the_settings_classes():
    names = {cls.__name__ for cls in settings_classes()}
    assert {"SolverSettings", "PressureSettings", "ContactParameters", "CouplingSettings", "IncipientMotionCase",
            "SettlingSettings", "ForcingSettings", "FixedCylinderCase", "SettlingDiscCase", "Disc", "Side"} <= names


@pytest.mark.parametrize("cls", settings_classes(), ids=lambda cls: cls.__name__)
def test_enum_fields_take_their_value_strings_and_refuse_anything_else(cls):
    """Each Enum field given as a member's value (or its name) holds the member; any other string is a ValueError
    that names ``Class.field`` and the valid values."""
    required = REQUIRED.get(cls.__name__, {})
    for field, enum_type, _ in _enum_fields(cls):
        for member in enum_type:
            for spelling in (member.value, member.name):
                instance = cls(**{**required, field: spelling})
                assert getattr(instance, field) is member, (cls.__name__, field, spelling)
        with pytest.raises(ValueError, match=rf"{cls.__name__}\.{field} must be one of .*'{list(enum_type)[0].value}'"):
            cls(**{**required, field: "no such option"})


def test_a_string_setting_changes_the_physics_it_names():
    """The defect behind this file: a disc in still water under ``gravity_placement="grid"`` (the paper's order) did
    not fall, because the string matched neither placement."""
    grid = Grid(16, 24, 0.02, 0.03)
    sides = BoundaryConditions(Side.periodic(), Side.periodic(), Side.no_slip(), Side.free_slip())
    falls = {}
    for placement in ("grid", GravityPlacement.GRID):
        scene = Scene(grid, sides, FluidProperties(), SolverSettings(time_step=2e-4, gravity_placement=placement),
                      (Disc((0.01, 0.02), 0.004, 2500.0),), coupling_scheme="paper", name="falling disc")
        simulation = CoupledSimulation(scene)
        simulation.run(steps=20)
        falls[str(placement)] = float(simulation.particles.velocity[0, 1])
    assert falls["grid"] < -1e-3 and falls["grid"] == falls[str(GravityPlacement.GRID)]


@pytest.mark.parametrize("change, field", [
    ({"particle_diameter": -0.01}, "particle_diameter"), ({"gravity": -9.8}, "gravity"), ({"gravity": 0.0}, "gravity"),
    ({"cells_per_diameter": 0}, "cells_per_diameter"), ({"cells_per_diameter": 8.5}, "cells_per_diameter"),
    ({"specific_gravity": 0.5}, "specific_gravity"), ({"specific_gravity": 1.0}, "specific_gravity"),
    ({"forcing_steps": 0}, "forcing_steps"), ({"pressure_drop_ratio": -1.0}, "pressure_drop_ratio"),
    ({"initial_gap": -0.5}, "initial_gap"), ({"time_step": 0.0}, "time_step"), ({"bed_particles": 1}, "bed_particles"),
    ({"contact": {"normal_stiffness": 1e5}}, "contact"), ({"reference_velocity": "far_upstream"}, "reference_velocity"),
])
def test_incipient_motion_case_refuses_bad_values_by_name(change, field):
    from mics_core.cases.incipient_motion import IncipientMotionCase

    with pytest.raises(ValueError, match=rf"IncipientMotionCase\.{field} must"):
        IncipientMotionCase(**change)


def test_incipient_motion_case_defaults_and_the_papers_values_are_accepted():
    from mics_core.cases.incipient_motion import IncipientMotionCase, SettlingSettings

    case = IncipientMotionCase(coupling_scheme="paper", gravity_placement="grid", time_step=None, initial_gap=-0.001,
                               settling=SettlingSettings(coupling_scheme="paper"))
    assert case.coupling_scheme.value == "paper" and case.settling.coupling_scheme.value == "paper"
    with pytest.raises(ValueError, match=r"SettlingSettings\.max_time must"):
        SettlingSettings(max_time=-1.0)


def _scene(discs, release=None):
    grid = Grid(16, 16, 0.04, 0.04)
    sides = BoundaryConditions(Side.periodic(), Side.periodic(), Side.no_slip(), Side.free_slip())
    return Scene(grid, sides, FluidProperties(), SolverSettings(time_step=2e-4), tuple(discs), release=release,
                 name="probe")


@pytest.mark.parametrize("discs, message", [
    ([Disc((0.02, 0.02), 0.008, 2500.0), Disc((0.024, 0.02), 0.008, 2500.0)], r"discs 0 and 1 overlap by δ/d = 0\.5 "),
    ([Disc((0.02, 0.001), 0.004, 2500.0)], r"disc 0 and the wall y = 0 m overlap by δ/d = 0\.25 "),
    ([Disc((0.001, 0.02), 0.008, 2500.0), Disc((0.039, 0.02), 0.008, 2500.0)], r"discs 0 and 1 overlap by δ/d = 0\.75 "),
])
def test_overlapping_free_or_held_discs_are_refused_before_the_first_step(discs, message):
    """Across a periodic side too (the last case: centres 2 mm apart through x = 0)."""
    with pytest.raises(ValueError, match=message + r".*overlap_limit = 0\.05"):
        CoupledSimulation(_scene(discs))


def test_a_held_disc_overlapping_a_fixed_one_is_refused():
    """A held disc is free after its release, so it counts (it used to blow up only then)."""
    from mics_core.scene import ReleaseAtTime

    scene = _scene([Disc((0.02, 0.02), 0.008, 2500.0, "fixed"), Disc((0.024, 0.02), 0.008, 2500.0, "held")],
                   release=ReleaseAtTime(1.0))
    with pytest.raises(ValueError, match=r"discs 0 and 1 overlap by δ/d = 0\.5 "):
        CoupledSimulation(scene)


def test_touching_discs_and_buried_fixed_discs_are_accepted():
    """Contact within the limit, and fixed discs cut by the floor or by one another (a bed's geometry), run."""
    touching = [Disc((0.02, 0.02), 0.008, 2500.0), Disc((0.0279, 0.02), 0.008, 2500.0)]  # δ/d = 0.0125
    buried = [Disc((0.01, 0.001), 0.008, 2500.0, "fixed"), Disc((0.014, 0.001), 0.008, 2500.0, "fixed")]
    for discs in (touching, buried):
        CoupledSimulation(_scene(discs)).run(steps=2)


def test_grid_and_disc_refuse_malformed_sizes():
    with pytest.raises(ValueError, match=r"Grid\.nx must be a whole number"):
        Grid(10.5, 8, 1.0, 1.0)
    with pytest.raises(ValueError, match=r"Disc\.position must be two numbers"):
        Disc((0.01, 0.005, 0.0), 0.01, 2500.0)
    assert type(Grid(10, 8, 1.0, 1.0).nx) is int


def test_a_scene_run_writes_its_output_file_without_a_given_config(tmp_path):
    """The scene's default configuration holds mixed lists (fluid = [ρ, ν, [g_x, g_y]]); they are stored as JSON."""
    from mics_core.cases.scene_case import SceneCase, run
    from mics_core.io import read_run

    path = tmp_path / "out" / "scene.h5"
    run(SceneCase(_scene([Disc((0.02, 0.02), 0.008, 2500.0)]), duration=0.001), output_path=path)
    stored = read_run(path)
    assert stored.config["fluid"] == [1000.0, 1e-6, [0.0, -9.8]]
    assert stored.config["discs"] == [[0.02, 0.02, 0.008, 2500.0, "free"]]
    assert sorted(p.name for p in path.parent.iterdir() if p.name.endswith(".tmp")) == []


def test_an_output_file_that_cannot_be_started_leaves_nothing(tmp_path):
    from mics_core.io import RunWriter

    path = tmp_path / "run.h5"
    with pytest.raises(TypeError):
        RunWriter(path, {"unstorable": object()}, units={"time": "s"})
    assert list(tmp_path.iterdir()) == []


def test_a_phase_that_a_rule_ends_early_reports_its_last_step_as_complete():
    calls = []
    simulation = CoupledSimulation(_scene([]))
    summary = simulation.run(steps=50, stop=lambda sim, report: sim.state.step >= 7,
                             progress=lambda phase, step, total: calls.append((step, total)), phase="rest")
    assert summary.steps == 7 and calls[-1] == (7, 7) and calls[-2] == (7, 50)


class _Colour(Enum):
    RED = "red"


def test_enum_member_lists_the_valid_values():
    from mics_core.parameters import enum_member

    assert enum_member(_Colour, "RED", "x") is _Colour.RED and enum_member(_Colour, "Red", "x") is _Colour.RED
    with pytest.raises(ValueError, match=r"where must be one of 'red' \(a _Colour or its value\), got 3"):
        enum_member(_Colour, 3, "where")
