"""Run output: HDF5 round trip, units attributes, XDMF well-formedness, CSV, atomic writes."""

import math
import xml.etree.ElementTree as ET

import h5py
import numpy as np
import pytest

from mics_core.cases import incipient_diagnostics as dg
from mics_core import io
from mics_core.cases.incipient_motion import EVENT_NAMES, TIME_SERIES_UNITS, IncipientMotionCase
from mics_core.grid import Grid


@pytest.fixture
def grid():
    return Grid(12, 10, 0.06, 0.05)


def _series(n=40, seed=0):
    rng = np.random.default_rng(seed)
    series = {name: rng.standard_normal(n) for name in TIME_SERIES_UNITS}
    series["step"] = np.arange(n, dtype=np.int64)
    series["time"] = 2e-4 * np.arange(n)
    series["gamma"][:5] = np.nan
    return series


def _fields(grid, seed):
    rng = np.random.default_rng(seed)
    return {name: rng.standard_normal(grid.shape) for name in io.SNAPSHOT_FIELDS}


def _write_run(path, grid, case, snapshots=3):
    series = _series()
    events = {"t_D": 0.01, "t_D_star": float("nan"), "t_D_torque": 0.009, "t_C1": 0.012, "t_C2": 0.02}
    stats = dg.onset_statistics(series, events)
    fields = [_fields(grid, k) for k in range(snapshots)]
    positions = [np.random.default_rng(10 + k).random((7, 2)) for k in range(snapshots)]
    with io.RunWriter(path, case, grid=grid, particle_diameters=np.full(7, 0.01), units=TIME_SERIES_UNITS,
                      time_unit=math.sqrt(case.particle_diameter / case.gravity), event_names=EVENT_NAMES) as out:
        for k in range(snapshots):
            out.append_snapshot(0.002 * k, 10 * k, fields[k], particle_positions=positions[k])
        assert not path.exists()  # nothing final before the run finishes
        out.write_time_series(series)
        out.write_events(events)
        out.write_statistics(stats)
    return series, events, stats, fields, positions


def test_round_trip(tmp_path, grid):
    case = IncipientMotionCase(snapshot_interval=10, time_step=None)
    path = tmp_path / "result.h5"
    series, events, stats, fields, positions = _write_run(path, grid, case)
    assert path.exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["result.h5", "result.time_series.csv", "result.xmf"]

    run = io.read_run(path)
    assert list(run.time_series) == list(series)
    for name, values in series.items():
        np.testing.assert_array_equal(run.time_series[name], values)
    assert run.time_series["step"].dtype.kind == "i"
    assert run.units == TIME_SERIES_UNITS
    assert set(run.events) == set(EVENT_NAMES)
    unit = math.sqrt(case.particle_diameter / case.gravity)
    for name, value in events.items():
        assert run.events[name] == pytest.approx(value, nan_ok=True)
        assert run.events_normalised[name] == pytest.approx(value / unit, nan_ok=True)
    for name, value in stats.as_dict().items():
        assert run.statistics[name] == pytest.approx(value, nan_ok=True)
    assert run.config == io.case_to_dict(case)
    assert run.config["gravity_placement"] == "particle_equation"
    assert run.config["contact"]["contact_end"] == case.contact.contact_end.value  # enums stored by value
    for key in ("mics_version", "git_revision", "git_tree", "numpy_version", "numba_version", "h5py_version", "python_version", "host", "utc_time"):
        assert run.provenance[key]

    snaps = run.snapshots
    assert len(snaps) == 3
    np.testing.assert_array_equal(snaps.times, [0.0, 0.002, 0.004])
    np.testing.assert_array_equal(snaps.steps, [0, 10, 20])
    np.testing.assert_array_equal(snaps.x, grid.centres(0))
    for k in range(3):
        snap = snaps.snapshot(k)
        for name in io.SNAPSHOT_FIELDS:
            np.testing.assert_array_equal(snap[name], fields[k][name])
        np.testing.assert_array_equal(snap["particle_position"], positions[k])
    assert snaps.field("vorticity").shape == (3,) + grid.shape
    assert snaps.nearest(0.0031) == 2

    with h5py.File(path, "r") as f:
        for name in TIME_SERIES_UNITS:
            assert f["time_series"][name].attrs["units"] == TIME_SERIES_UNITS[name]
        for name, unit in io.SNAPSHOT_FIELDS.items():
            assert f["snapshots"][name].shape == (3,) + grid.shape
            assert f["snapshots"][name].attrs["units"] == unit
        cfg = f["config"].attrs
        assert cfg["contact.normal_stiffness"] == case.contact.normal_stiffness
        assert cfg["reference_velocity"] == "centre_height"
        assert isinstance(cfg["time_step"], h5py.Empty)  # None

    csv_series, csv_units = io.read_time_series_csv(tmp_path / "result.time_series.csv")
    assert csv_units == TIME_SERIES_UNITS
    for name, values in series.items():
        np.testing.assert_array_equal(csv_series[name], values)
    assert io.read_time_series(path).keys() == series.keys()


def test_xdmf_well_formed_and_references_datasets(tmp_path, grid):
    path = tmp_path / "run.h5"
    _write_run(path, grid, IncipientMotionCase())
    root = ET.parse(tmp_path / "run.xmf").getroot()
    assert root.tag == "Xdmf"
    collection = root.find("Domain/Grid")
    assert collection.get("GridType") == "Collection" and collection.get("CollectionType") == "Temporal"
    grids = collection.findall("Grid")
    assert len(grids) == 3
    nx, ny = grid.shape
    with h5py.File(path, "r") as f:
        for k, g in enumerate(grids):
            assert float(g.find("Time").get("Value")) == pytest.approx(f["snapshots/time"][k])
            topology = g.find("Topology")
            assert topology.get("Dimensions") == f"{nx + 1} {ny + 1}"
            item = g.find("Geometry/DataItem")
            file_name, _, dataset = item.text.strip().partition(":")
            assert file_name == "run.h5"
            assert f[dataset].shape == tuple(int(v) for v in item.get("Dimensions").split())
            attributes = g.findall("Attribute")
            names = [attribute.get("Name") for attribute in attributes]
            assert sorted(names) == sorted({*io.SNAPSHOT_FIELDS, io.VELOCITY_VECTOR} - set(io.VELOCITY_COMPONENTS))
            slabs = []
            for attribute in attributes:
                assert attribute.get("Center") == "Cell"
                item = attribute.find("DataItem")
                if attribute.get("Name") == io.VELOCITY_VECTOR:
                    assert attribute.get("AttributeType") == "Vector"
                    assert item.get("ItemType") == "Function" and item.get("Dimensions") == f"{nx} {ny} 3"
                    slabs += item.findall("DataItem")
                else:
                    assert attribute.get("AttributeType") == "Scalar"
                    slabs.append(item)
            assert len(slabs) == len(io.SNAPSHOT_FIELDS)
            for slab in slabs:
                assert slab.get("ItemType") == "HyperSlab"
                assert slab.get("Dimensions") == f"{nx} {ny}"
                selection, data = slab.findall("DataItem")
                start, stride, count = np.array(selection.text.split(), dtype=int).reshape(3, 3)
                assert list(start) == [k, 0, 0] and list(stride) == [1, 1, 1] and list(count) == [1, nx, ny]
                file_name, _, dataset = data.text.strip().partition(":")
                assert file_name == "run.h5"
                assert f[dataset].shape == tuple(int(v) for v in data.get("Dimensions").split())
        # node coordinates in the C order of the cell data: node (i, j) = (x_faces[i], y_faces[j])
        nodes = f["snapshots/nodes"][()].reshape(nx + 1, ny + 1, 2)
        np.testing.assert_allclose(nodes[:, 0, 0], grid.faces(0))
        np.testing.assert_allclose(nodes[0, :, 1], grid.faces(1))


def test_atomic_write_leaves_nothing_on_failure(tmp_path, grid):
    path = tmp_path / "result.h5"
    with pytest.raises(RuntimeError, match="solver blew up"):
        with io.RunWriter(path, IncipientMotionCase(), grid=grid, units=TIME_SERIES_UNITS) as out:
            out.append_snapshot(0.0, 0, _fields(grid, 0))
            out.write_time_series(_series())
            raise RuntimeError("solver blew up")
    assert list(tmp_path.iterdir()) == []

    with pytest.raises(RuntimeError):
        with io.RunWriter(path, IncipientMotionCase(), units=TIME_SERIES_UNITS, keep_failed=True):
            raise RuntimeError("again")
    assert [p.name for p in tmp_path.iterdir()] == ["result.failed.h5"]


def test_unknown_column_and_bad_shapes_rejected(tmp_path, grid):
    with io.RunWriter(tmp_path / "a.h5", {"name": "plain mapping"}, grid=grid, units=TIME_SERIES_UNITS) as out:
        with pytest.raises(ValueError, match="without units"):
            out.write_time_series({"time": np.zeros(3), "mystery": np.zeros(3)})
        with pytest.raises(ValueError, match="one length"):
            out.write_time_series({"time": np.zeros(3), "drag": np.zeros(4)})
        with pytest.raises(ValueError, match="shape"):
            out.append_snapshot(0.0, 0, {name: np.zeros((3, 3)) for name in io.SNAPSHOT_FIELDS})
    run = io.read_run(tmp_path / "a.h5")
    assert run.config == {"name": "plain mapping"} and len(run.snapshots) == 0


def test_extra_columns_with_units_and_recorder(tmp_path):
    recorder = io.TimeSeriesRecorder()
    for k in range(4):
        recorder.append(step=k, time=0.1 * k, extra=k**2)
    with pytest.raises(ValueError, match="missing"):
        recorder.append(step=5, time=0.5)
    series = recorder.as_dict()
    assert series["step"].dtype.kind == "i" and list(series["extra"]) == [0, 1, 4, 9]
    units = dict(TIME_SERIES_UNITS, extra="m")
    with io.RunWriter(tmp_path / "b.h5", IncipientMotionCase(), units=units, write_csv=False) as out:
        out.write_time_series(series)
    run = io.read_run(tmp_path / "b.h5")
    assert run.units["extra"] == "m"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["b.h5"]


def test_flatten_config():
    flat = io.flatten_config(io.case_to_dict(IncipientMotionCase()))
    assert flat["onset.rotation_threshold"] == 1.0
    assert flat["pressure.preconditioner"] == "multigrid"
    assert "contact" not in flat


def test_core_output_modules_import_no_study_dependencies():
    import subprocess
    import sys

    code = "import sys, mics_core.io, mics_core.cases.incipient_diagnostics; print(sorted(m for m in ('pandas', 'matplotlib', 'pydantic') if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def test_xdmf_opens_in_vtk_with_velocity_as_a_vector(tmp_path, grid):
    """VTK's XDMF reader (the one ParaView uses) reads every snapshot: field names, shapes, values
    and cell positions equal the HDF5 data; velocity is one 3-component vector (u_x, u_y, 0)."""
    xdmf = pytest.importorskip("vtkmodules.vtkIOXdmf2")
    from vtkmodules.util.numpy_support import vtk_to_numpy
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkFiltersCore import vtkCellCenters

    path = tmp_path / "run.h5"
    _write_run(path, grid, IncipientMotionCase())
    reader = xdmf.vtkXdmfReader()
    reader.SetFileName(str(tmp_path / "run.xmf"))
    reader.UpdateInformation()
    times = reader.GetOutputInformation(0).Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS())
    nx, ny = grid.shape
    with h5py.File(path, "r") as f:
        snapshots = f["snapshots"]
        np.testing.assert_allclose(times, snapshots["time"][()])
        x_centres, y_centres = np.meshgrid(snapshots["x"][()], snapshots["y"][()], indexing="ij")
        for k, time in enumerate(times):
            reader.UpdateTimeStep(time)
            output = reader.GetOutputDataObject(0)
            assert output.GetClassName() == "vtkStructuredGrid" and output.GetNumberOfCells() == nx * ny
            cells = output.GetCellData()
            arrays = {cells.GetArrayName(i): vtk_to_numpy(cells.GetArray(i)) for i in range(cells.GetNumberOfArrays())}
            assert set(arrays) == {"velocity", "pressure", "vorticity", "volume_fraction"}
            velocity = arrays["velocity"]
            assert velocity.shape == (nx * ny, 3)
            # VTK's cell order: the XDMF fastest index (y) first, i.e. C order of the (nx, ny) datasets
            np.testing.assert_array_equal(velocity[:, 0], snapshots["velocity_x"][k].ravel())
            np.testing.assert_array_equal(velocity[:, 1], snapshots["velocity_y"][k].ravel())
            np.testing.assert_array_equal(velocity[:, 2], 0.0)
            for name in ("pressure", "vorticity", "volume_fraction"):
                assert arrays[name].shape == (nx * ny,)
                np.testing.assert_array_equal(arrays[name], snapshots[name][k].ravel())
            centres = vtkCellCenters()
            centres.SetInputData(output)
            centres.Update()
            points = vtk_to_numpy(centres.GetOutput().GetPoints().GetData())
            np.testing.assert_allclose(points[:, 0], x_centres.ravel(), atol=1e-12)
            np.testing.assert_allclose(points[:, 1], y_centres.ravel(), atol=1e-12)
