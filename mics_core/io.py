"""Run output: one HDF5 file per run, an XDMF file next to it for ParaView, the time series as CSV.

No physics here; h5py and numpy only (plus the standard library).

File layout (``<name>.h5``)
    root attributes  ``format`` ("mics-run"), ``format_version``, ``config_json`` (the case as JSON:
                     nested dataclasses as objects, enums as their values, tuples as lists)
    /config          one attribute per configuration entry, nested dataclasses flattened with dotted
                     names (``contact.normal_stiffness``); enums as values; None as an empty attribute
    /provenance      attributes: mics version, git revision (``git rev-parse HEAD``, "unknown" when not
                     available), python/numpy/numba/h5py versions, host, platform, UTC time of writing
    /time_series     one 1-D dataset per column (one row per forcing step), each with a ``units``
                     attribute (the units the caller passed, e.g. a case's TIME_SERIES_UNITS); ``columns`` keeps
                     the column order
    /events          one attribute per event time [s] (e.g. the incipient-motion case's ``t_D``, ``t_C1``) and
                     ``<name>_normalised`` = t / ``time_unit``, plus ``time_unit`` [s] (the caller's scale, e.g.
                     √(d/g)); NaN where an event did not happen
    /statistics      attributes, one per statistic (a mapping of numbers from the caller)
    /snapshots       resizable datasets appended during the run (:class:`SnapshotWriter`):
                     ``time`` (n,) [s], ``step`` (n,), one (n, nx, ny) dataset per field on interior
                     cells (``velocity_x``, ``velocity_y`` [m/s], ``pressure`` [Pa], ``vorticity`` [1/s],
                     ``volume_fraction`` [1]), each with ``units``; written once: cell-centre coordinates
                     ``x`` (nx,), ``y`` (ny,), face coordinates ``x_faces``, ``y_faces`` and the mesh nodes
                     ``nodes`` ((nx+1)(ny+1), 2) for XDMF; optionally ``particle_position`` (n, n_p, 2) [m]
                     with ``particle_diameter`` (n_p,) [m].

XDMF (``<name>.xmf``) [choice]
    A temporal collection with one grid per snapshot; each field is a cell-centred attribute read
    from the HDF5 dataset through a hyperslab (start k 0 0, stride 1 1 1, count 1 nx ny). The fields
    are stored in the code's (x, y) C order, so y is the fastest index. XDMF's rectilinear meshes
    (2DCoRectMesh, 2DRectMesh) take the fastest index as X, which would show every field transposed;
    the mesh is therefore written as a 2DSMesh of dimensions (nx+1, ny+1) with explicit XY node
    coordinates (``/snapshots/nodes``, in the same C order), which places each cell where it is
    without copying or transposing the data.
    Velocity is one attribute ``velocity`` (AttributeType Vector, Center Cell) with **3 components**
    (u_x, u_y, 0): a Function DataItem ``JOIN($0, $1, 0 * $0)`` of the ``velocity_x`` and
    ``velocity_y`` hyperslabs, so nothing is duplicated in the HDF5 file. Three components because
    ParaView/VTK treat 3-component arrays as vectors (glyphs, stream tracers, magnitude); a
    2-component attribute is shown as a generic array. The other fields stay scalars. Checked with
    VTK's ``vtkXdmfReader`` (the reader ParaView uses; tests/test_io.py). meshio 5.3 cannot read this
    file at all (its XDMF reader handles neither structured meshes, hyperslabs nor temporal collections).

Atomic writes
    Everything is written to a temporary name in the same directory (``.<name>.h5.<pid>.tmp``);
    :meth:`RunWriter.close` writes the CSV and XDMF side files (each also via a temporary name and
    :func:`os.replace`) and then renames the HDF5 file into place with :func:`os.replace` as its very
    last action. So: **a result file ``<name>.h5`` exists ⇒ it is complete** (the study service relies
    on this). If the run fails inside ``with RunWriter(...)`` the temporary file is removed and no
    final file appears (``keep_failed=True`` keeps it as ``<name>.failed.h5`` for inspection).
"""

from __future__ import annotations

import csv
import dataclasses
import datetime as _dt
import json
import os
import platform
import subprocess
import sys
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from enum import Enum
from importlib import metadata
from pathlib import Path

import h5py
import numpy as np

from .grid import Grid

__all__ = [
    "FORMAT_VERSION",
    "SNAPSHOT_FIELDS",
    "case_to_dict",
    "flatten_config",
    "provenance",
    "TimeSeriesRecorder",
    "SnapshotWriter",
    "RunWriter",
    "write_xdmf",
    "write_time_series_csv",
    "read_time_series_csv",
    "read_time_series",
    "Snapshots",
    "RunData",
    "read_run",
]

FORMAT_VERSION = 1


SNAPSHOT_FIELDS: dict[str, str] = {
    "velocity_x": "m/s",
    "velocity_y": "m/s",
    "pressure": "Pa",
    "vorticity": "1/s",
    "volume_fraction": "1",
}
"""Default snapshot fields (interior cells) and their units."""


# --------------------------------------------------------------------------------------------
# Configuration and provenance
# --------------------------------------------------------------------------------------------
def case_to_dict(case) -> dict:
    """A case (frozen dataclass, possibly nested) as plain JSON-able data.

    Dataclasses become dicts of their fields, enums their values, tuples lists, numpy scalars
    Python numbers. A mapping is converted entry by entry.
    """

    def convert(value):
        if dataclasses.is_dataclass(value) and not isinstance(value, type):
            return {f.name: convert(getattr(value, f.name)) for f in dataclasses.fields(value)}
        if isinstance(value, Enum):
            return convert(value.value)
        if isinstance(value, Mapping):
            return {str(k): convert(v) for k, v in value.items()}
        if isinstance(value, (list, tuple)):
            return [convert(v) for v in value]
        if isinstance(value, np.generic):
            return value.item()
        if isinstance(value, np.ndarray):
            return value.tolist()
        return value

    out = convert(case)
    if not isinstance(out, dict):
        raise TypeError(f"a case must be a dataclass or a mapping, got {type(case).__name__}")
    return out


def flatten_config(config: Mapping, prefix: str = "") -> dict:
    """Nested dict → flat dict with dotted names (``{"contact": {"friction": .5}}`` → ``contact.friction``)."""
    flat: dict = {}
    for key, value in config.items():
        name = f"{prefix}{key}"
        if isinstance(value, Mapping):
            flat.update(flatten_config(value, name + "."))
        else:
            flat[name] = value
    return flat


def _git(*arguments: str) -> str | None:
    """stdout of ``git arguments`` run in the package's directory, stripped; None if git fails or is missing. Without
    optional locks (``GIT_OPTIONAL_LOCKS=0``), so a status query never takes the index lock from a concurrent git."""
    try:
        result = subprocess.run(
            ["git", *arguments],
            cwd=Path(__file__).resolve().parent,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
            env={**os.environ, "GIT_OPTIONAL_LOCKS": "0"},
        )
    except (OSError, subprocess.SubprocessError):
        return None
    return result.stdout.strip() if result.returncode == 0 else None


def _git_revision() -> str:
    revision = _git("rev-parse", "HEAD")
    return revision if revision else "unknown"


def _git_tree() -> str:
    """"clean" when the tracked code (Python files, pyproject.toml) is that of the revision, "modified" when some
    differs (the numbers then come from code no revision holds), "unknown" outside a git checkout. Data files are
    left out: a validation cache rewritten in the working tree does not change the code."""
    status = _git("status", "--porcelain", "--untracked-files=no", "--", "*.py", "pyproject.toml")
    if status is None:
        return "unknown"
    return "modified" if status else "clean"


def _version(package: str) -> str:
    try:
        return metadata.version(package)
    except metadata.PackageNotFoundError:
        return "not installed"


def provenance() -> dict[str, str]:
    """Code and environment of this run: versions, git revision and whether the tracked files differ from it
    (``git_tree``), host, UTC time (all strings)."""
    from . import __version__

    return {
        "mics_version": __version__,
        "git_revision": _git_revision(),
        "git_tree": _git_tree(),
        "python_version": platform.python_version(),
        "numpy_version": np.__version__,
        "numba_version": _version("numba"),
        "h5py_version": h5py.__version__,
        "host": platform.node(),
        "platform": platform.platform(),
        "utc_time": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "command": " ".join(sys.argv),
    }


def _attribute_value(value):
    """A value HDF5 can store as an attribute (None → empty attribute; mixed lists → JSON)."""
    if value is None:
        return h5py.Empty("f8")
    if isinstance(value, (bool, int, float, str, np.generic)):
        return value
    if isinstance(value, (list, tuple)):
        try:
            arr = np.asarray(value)
        except ValueError:  # ragged (e.g. [ρ, ν, [g_x, g_y]]): JSON below
            arr = None
        if arr is not None and arr.dtype.kind in "biuf" and arr.size:
            return arr
        return json.dumps(list(value))
    return json.dumps(value)


def _attribute_python(value):
    if isinstance(value, h5py.Empty):
        return None
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return value.decode()
    return value


# --------------------------------------------------------------------------------------------
# Time series in memory and as CSV
# --------------------------------------------------------------------------------------------
class TimeSeriesRecorder:
    """Collects one row per step in memory (a few thousand rows of ~30 floats) for the run loop.

    ``append(step=..., time=..., drag=..., ...)``; ``as_dict()`` → {column: ndarray}. Every row must
    carry the same columns as the first one.
    """

    def __init__(self) -> None:
        self._columns: list[str] | None = None
        self._rows: list[list[float]] = []

    def append(self, **values) -> None:
        if self._columns is None:
            self._columns = list(values)
        elif set(values) != set(self._columns):
            missing = set(self._columns) - set(values)
            extra = set(values) - set(self._columns)
            raise ValueError(f"time-series row differs from the first row: missing {sorted(missing)}, extra {sorted(extra)}")
        self._rows.append([float(values[c]) for c in self._columns])

    def __len__(self) -> int:
        return len(self._rows)

    def as_dict(self) -> dict[str, np.ndarray]:
        if self._columns is None:
            return {}
        table = np.array(self._rows, dtype=float).reshape(len(self._rows), len(self._columns))
        out = {c: table[:, i].copy() for i, c in enumerate(self._columns)}
        for integer in ("step", "pressure_outer_iterations", "pressure_inner_iterations"):
            if integer in out and np.all(np.isfinite(out[integer])):
                out[integer] = out[integer].astype(np.int64)
        return out


def _check_series(series: Mapping[str, np.ndarray], units: Mapping[str, str]) -> dict[str, np.ndarray]:
    arrays = {name: np.asarray(values) for name, values in series.items()}
    lengths = {name: a.shape for name, a in arrays.items()}
    if len({s for s in lengths.values()}) > 1 or any(len(s) != 1 for s in lengths.values()):
        raise ValueError(f"time-series columns must be 1-D of one length, got {lengths}")
    unknown = [name for name in arrays if name not in units]
    if unknown:
        raise ValueError(f"time-series columns without units: {unknown}; pass them in `units` (known: {sorted(units)})")
    return arrays


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def write_time_series_csv(path, series: Mapping[str, np.ndarray], units: Mapping[str, str]) -> Path:
    """Write the time series as CSV (atomically): a ``# units: name=unit; ...`` comment line, a header
    of column names, one row per step (``repr`` floats, so values round-trip exactly). ``units`` names the
    columns the series may have and their units (the caller's contract, e.g. a case's ``TIME_SERIES_UNITS``)."""
    path = Path(path)
    arrays = _check_series(series, units)
    tmp = _temporary(path)
    try:
        with open(tmp, "w", newline="") as fh:
            fh.write("# units: " + "; ".join(f"{name}={units[name]}" for name in arrays) + "\n")
            writer = csv.writer(fh)
            writer.writerow(list(arrays))
            for row in zip(*arrays.values()):
                writer.writerow([repr(v.item()) for v in row])
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def read_time_series_csv(path) -> tuple[dict[str, np.ndarray], dict[str, str]]:
    """Read a CSV written by :func:`write_time_series_csv` → (series, units)."""
    with open(path, newline="") as fh:
        first = fh.readline()
        units = {}
        if first.startswith("# units: "):
            for item in first[len("# units: ") :].strip().split("; "):
                name, _, unit = item.partition("=")
                units[name] = unit
        reader = csv.reader(fh)
        header = next(reader)
        rows = [[float(v) for v in row] for row in reader]
    table = np.array(rows, dtype=float).reshape(len(rows), len(header))
    return {name: table[:, i] for i, name in enumerate(header)}, units


# --------------------------------------------------------------------------------------------
# Snapshots
# --------------------------------------------------------------------------------------------
class SnapshotWriter:
    """Appends field snapshots on interior cells to resizable datasets of an open HDF5 group.

    Parameters
    ----------
    group : h5py.Group
        Where the datasets go (``/snapshots`` of a run file).
    grid : Grid
    fields : mapping name → unit
        The fields of every snapshot (default :data:`SNAPSHOT_FIELDS`).
    particle_diameters : array_like (n_p,), optional
        If given, every snapshot also stores the particle positions (n_p, 2) [m].
    """

    def __init__(self, group: h5py.Group, grid: Grid, fields: Mapping[str, str] = SNAPSHOT_FIELDS, particle_diameters=None):
        self.group = group
        self.grid = grid
        self.fields = dict(fields)
        nx, ny = grid.shape
        group.attrs["nx"], group.attrs["ny"] = nx, ny
        for name, values in (("x", grid.centres(0)), ("y", grid.centres(1)), ("x_faces", grid.faces(0)), ("y_faces", grid.faces(1))):
            group.create_dataset(name, data=values).attrs["units"] = "m"
        xf, yf = np.meshgrid(grid.faces(0), grid.faces(1), indexing="ij")
        nodes = group.create_dataset("nodes", data=np.stack([xf.ravel(), yf.ravel()], axis=1))
        nodes.attrs["units"] = "m"
        nodes.attrs["description"] = "mesh nodes (x, y), C order over (x faces, y faces), for the XDMF 2DSMesh"
        group.create_dataset("time", shape=(0,), maxshape=(None,), dtype="f8", chunks=(64,)).attrs["units"] = "s"
        group.create_dataset("step", shape=(0,), maxshape=(None,), dtype="i8", chunks=(64,)).attrs["units"] = "1"
        for name, unit in self.fields.items():
            ds = group.create_dataset(name, shape=(0, nx, ny), maxshape=(None, nx, ny), dtype="f8", chunks=(1, nx, ny))
            ds.attrs["units"] = unit
            ds.attrs["centring"] = "cell"
        self.particles = particle_diameters is not None
        if self.particles:
            diam = np.asarray(particle_diameters, dtype=float).ravel()
            group.create_dataset("particle_diameter", data=diam).attrs["units"] = "m"
            group.create_dataset(
                "particle_position", shape=(0, diam.size, 2), maxshape=(None, diam.size, 2), dtype="f8", chunks=(1, diam.size, 2)
            ).attrs["units"] = "m"

    @property
    def count(self) -> int:
        """Number of snapshots written."""
        return int(self.group["time"].shape[0])

    def append(self, time: float, step: int, fields: Mapping[str, np.ndarray], particle_positions=None) -> int:
        """Append one snapshot (every configured field, interior shape (nx, ny)); returns its index."""
        missing = set(self.fields) - set(fields)
        if missing:
            raise ValueError(f"snapshot lacks fields {sorted(missing)}")
        shape = self.grid.shape
        for name in self.fields:
            if np.shape(fields[name]) != shape:
                raise ValueError(f"snapshot field {name!r} has shape {np.shape(fields[name])}, expected interior {shape}")
        if self.particles and particle_positions is None:
            raise ValueError("this writer stores particle positions: pass particle_positions")
        k = self.count
        for name in ("time", "step"):
            self.group[name].resize((k + 1,))
        self.group["time"][k] = time
        self.group["step"][k] = step
        for name in self.fields:
            ds = self.group[name]
            ds.resize((k + 1,) + shape)
            ds[k] = np.asarray(fields[name], dtype=float)
        if self.particles:
            ds = self.group["particle_position"]
            ds.resize((k + 1,) + ds.shape[1:])
            ds[k] = np.asarray(particle_positions, dtype=float).reshape(ds.shape[1:])
        return k


# --------------------------------------------------------------------------------------------
# XDMF
# --------------------------------------------------------------------------------------------
def _is_snapshot_field(group: h5py.Group, name: str, shape: tuple[int, int]) -> bool:
    ds = group[name]
    return name != "particle_position" and isinstance(ds, h5py.Dataset) and ds.ndim == 3 and ds.shape[1:] == shape


VELOCITY_COMPONENTS = ("velocity_x", "velocity_y")
"""Snapshot datasets joined into the XDMF vector attribute :data:`VELOCITY_VECTOR`."""

VELOCITY_VECTOR = "velocity"
"""Name of the XDMF velocity attribute [m/s]: AttributeType Vector with 3 components (u_x, u_y, 0)."""


def _hyperslab(parent: ET.Element, ref: str, name: str, k: int, n: int, nx: int, ny: int) -> ET.Element:
    """DataItem selecting snapshot ``k`` (nx, ny) of the (n, nx, ny) dataset ``/snapshots/<name>``."""
    slab = ET.SubElement(parent, "DataItem", ItemType="HyperSlab", Dimensions=f"{nx} {ny}", Type="HyperSlab")
    selection = ET.SubElement(slab, "DataItem", Dimensions="3 3", Format="XML", NumberType="Int")
    selection.text = f"{k} 0 0 1 1 1 1 {nx} {ny}"
    data = ET.SubElement(slab, "DataItem", Dimensions=f"{n} {nx} {ny}", NumberType="Float", Precision="8", Format="HDF")
    data.text = f"{ref}:/snapshots/{name}"
    return slab


def write_xdmf(h5_path, xdmf_path=None, reference_name: str | None = None) -> Path | None:
    """Write the XDMF description of the snapshots of a run file (atomically).

    Parameters
    ----------
    h5_path : path
        The run file to read the snapshot layout from (may be the temporary file of a writer).
    xdmf_path : path, optional
        Default: ``h5_path`` with suffix ``.xmf``.
    reference_name : str, optional
        File name the XDMF refers to (relative, same directory); default ``h5_path``'s name.

    Returns
    -------
    Path or None
        The XDMF path, or None if the file has no snapshots group.
    """
    h5_path = Path(h5_path)
    xdmf_path = Path(xdmf_path) if xdmf_path is not None else h5_path.with_suffix(".xmf")
    ref = reference_name or h5_path.name
    with h5py.File(h5_path, "r") as f:
        if "snapshots" not in f:
            return None
        g = f["snapshots"]
        nx, ny = int(g.attrs["nx"]), int(g.attrs["ny"])
        times = g["time"][()]
        n = times.size
        fields = [name for name in g if _is_snapshot_field(g, name, (nx, ny))]
    root = ET.Element("Xdmf", Version="2.0")
    domain = ET.SubElement(root, "Domain")
    collection = ET.SubElement(domain, "Grid", Name="snapshots", GridType="Collection", CollectionType="Temporal")
    for k in range(n):
        grid = ET.SubElement(collection, "Grid", Name=f"snapshot_{k:06d}", GridType="Uniform")
        ET.SubElement(grid, "Time", Value=repr(float(times[k])))
        ET.SubElement(grid, "Topology", TopologyType="2DSMesh", Dimensions=f"{nx + 1} {ny + 1}")
        geometry = ET.SubElement(grid, "Geometry", GeometryType="XY")
        item = ET.SubElement(
            geometry, "DataItem", Dimensions=f"{(nx + 1) * (ny + 1)} 2", NumberType="Float", Precision="8", Format="HDF"
        )
        item.text = f"{ref}:/snapshots/nodes"
        vector = all(component in fields for component in VELOCITY_COMPONENTS)
        if vector:
            attribute = ET.SubElement(grid, "Attribute", Name=VELOCITY_VECTOR, AttributeType="Vector", Center="Cell")
            join = ET.SubElement(attribute, "DataItem", ItemType="Function", Function="JOIN($0, $1, 0 * $0)", Dimensions=f"{nx} {ny} 3")
            for component in VELOCITY_COMPONENTS:
                _hyperslab(join, ref, component, k, n, nx, ny)
        for name in fields:
            if vector and name in VELOCITY_COMPONENTS:
                continue
            attribute = ET.SubElement(grid, "Attribute", Name=name, AttributeType="Scalar", Center="Cell")
            _hyperslab(attribute, ref, name, k, n, nx, ny)
    ET.indent(root)
    tmp = _temporary(xdmf_path)
    try:
        with open(tmp, "wb") as fh:
            fh.write(b'<?xml version="1.0" ?>\n<!DOCTYPE Xdmf SYSTEM "Xdmf.dtd" []>\n')
            fh.write(ET.tostring(root, encoding="utf-8"))
            fh.write(b"\n")
        os.replace(tmp, xdmf_path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return xdmf_path


# --------------------------------------------------------------------------------------------
# Writing a run
# --------------------------------------------------------------------------------------------
class RunWriter:
    """Writes one run into ``path`` (an ``.h5`` file) atomically; use as a context manager.

    Parameters
    ----------
    path : path
        Final HDF5 file name; the CSV (``<stem>.time_series.csv``) and XDMF (``<stem>.xmf``) go next to it.
    case : dataclass or mapping
        The configuration (stored as JSON and as flattened attributes).
    grid : Grid, optional
        Needed for snapshots.
    units : mapping
        Units of the time-series columns, from the caller (e.g. a case module's ``TIME_SERIES_UNITS``):
        :meth:`write_time_series` accepts exactly these columns (a superset of the series is fine).
    snapshot_fields : mapping name → unit
        Fields of each snapshot (default :data:`SNAPSHOT_FIELDS`).
    particle_diameters : array_like, optional
        Store particle positions with each snapshot.
    time_unit : float, optional
        The time scale [s] (e.g. √(d/g)) by which event times are normalised; NaN normalised times without it.
    event_names : sequence of str
        Events :meth:`write_events` requires (other names are allowed as well).
    write_csv, write_xdmf_file : bool
        Side files (default True; the XDMF only if there are snapshots).
    keep_failed : bool
        On failure keep the partial file as ``<stem>.failed.h5`` instead of deleting it.

    Examples
    --------
    >>> with RunWriter(folder / "result.h5", case, grid=grid, units=UNITS, time_unit=tau,
    ...                event_names=("t_C1",)) as out:   # doctest: +SKIP
    ...     out.append_snapshot(t, step, fields)
    ...     out.write_time_series(recorder.as_dict())
    ...     out.write_events(events); out.write_statistics(stats)
    """

    def __init__(
        self,
        path,
        case,
        *,
        grid: Grid | None = None,
        units: Mapping[str, str],
        snapshot_fields: Mapping[str, str] = SNAPSHOT_FIELDS,
        particle_diameters=None,
        time_unit: float | None = None,
        event_names: tuple[str, ...] = (),
        write_csv: bool = True,
        write_xdmf_file: bool = True,
        keep_failed: bool = False,
    ):
        self.path = Path(path)
        self.tmp_path = _temporary(self.path)
        self.units = dict(units)
        self.event_names = tuple(event_names)
        self.write_csv = write_csv
        self.write_xdmf_file = write_xdmf_file
        self.keep_failed = keep_failed
        self.config = case_to_dict(case)
        self.time_unit = time_unit
        self._series: dict[str, np.ndarray] | None = None
        self.snapshots = None
        self.file = h5py.File(self.tmp_path, "w")
        try:
            self.file.attrs["format"] = "mics-run"
            self.file.attrs["format_version"] = FORMAT_VERSION
            self.file.attrs["config_json"] = json.dumps(self.config, sort_keys=True)
            config_group = self.file.create_group("config")
            for name, value in flatten_config(self.config).items():
                config_group.attrs[name] = _attribute_value(value)
            prov = self.file.create_group("provenance")
            for name, value in provenance().items():
                prov.attrs[name] = value
            if grid is not None:
                self.snapshots = SnapshotWriter(self.file.create_group("snapshots"), grid, snapshot_fields,
                                                particle_diameters)
        except BaseException:  # nothing of a file that could not be started is left behind
            keep, self.keep_failed = self.keep_failed, False
            try:
                self.abort()
            finally:
                self.keep_failed = keep
            raise

    # -- context manager --------------------------------------------------------------------
    def __enter__(self) -> "RunWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> bool:
        if exc_type is None:
            self.close()
        else:
            self.abort()
        return False

    # -- content ----------------------------------------------------------------------------
    def append_snapshot(self, time: float, step: int, fields: Mapping[str, np.ndarray], particle_positions=None) -> int:
        """Append a field snapshot (see :class:`SnapshotWriter`); flushes the file."""
        if self.snapshots is None:
            raise ValueError("this RunWriter was created without a grid: it cannot store snapshots")
        k = self.snapshots.append(time, step, fields, particle_positions)
        self.file.flush()
        return k

    def write_time_series(self, series: Mapping[str, np.ndarray]) -> None:
        """Store the time series (dict of 1-D arrays of one length, keyed by names of ``units``)."""
        arrays = _check_series(series, self.units)
        if "time_series" in self.file:
            del self.file["time_series"]
        group = self.file.create_group("time_series")
        group.attrs["columns"] = list(arrays)
        for name, values in arrays.items():
            group.create_dataset(name, data=values).attrs["units"] = self.units[name]
        self._series = arrays

    def write_events(self, events: Mapping[str, float]) -> None:
        """Store the event times [s] (the ``event_names`` and any others) and their values over ``time_unit``."""
        missing = [name for name in self.event_names if name not in events]
        if missing:
            raise ValueError(f"events lack {missing}")
        group = self.file.require_group("events")
        unit = self.time_unit if self.time_unit else float("nan")
        group.attrs["time_unit"] = unit
        group.attrs["units"] = "s; *_normalised in t/time_unit"
        for name, value in events.items():
            group.attrs[name] = float(value)
            group.attrs[f"{name}_normalised"] = float(value) / unit

    def write_statistics(self, statistics) -> None:
        """Store the statistics (an object with ``as_dict()`` or a mapping of numbers)."""
        values = statistics.as_dict() if hasattr(statistics, "as_dict") else dict(statistics)
        group = self.file.require_group("statistics")
        for name, value in values.items():
            group.attrs[name] = _attribute_value(value)

    # -- finishing --------------------------------------------------------------------------
    def finish(self, series: Mapping[str, np.ndarray], events: Mapping[str, float], statistics) -> Path:
        """Store the time series, events and statistics, then :meth:`close` (atomic rename). Returns the final path."""
        self.write_time_series(series)
        self.write_events(events)
        self.write_statistics(statistics)
        return self.close()

    def close(self) -> Path:
        """Finish: side files first, then the atomic rename of the HDF5 file. Returns the final path."""
        if self.file is None:
            return self.path
        try:
            self.file.close()
            self.file = None
            if self.write_csv and self._series is not None:
                write_time_series_csv(self.path.with_name(self.path.stem + ".time_series.csv"), self._series, self.units)
            if self.write_xdmf_file and self.snapshots is not None and self.snapshots_count() > 0:
                write_xdmf(self.tmp_path, self.path.with_suffix(".xmf"), reference_name=self.path.name)
            os.replace(self.tmp_path, self.path)
        except BaseException:
            self.abort()
            raise
        return self.path

    def snapshots_count(self) -> int:
        with h5py.File(self.tmp_path, "r") as f:
            return int(f["snapshots/time"].shape[0]) if "snapshots" in f else 0

    def abort(self) -> None:
        """Drop the partial output (or keep it as ``<stem>.failed.h5`` with ``keep_failed``)."""
        if self.file is not None:
            try:
                self.file.close()
            finally:
                self.file = None
        if self.tmp_path.exists():
            if self.keep_failed:
                os.replace(self.tmp_path, self.path.with_name(self.path.stem + ".failed.h5"))
            else:
                self.tmp_path.unlink()


# --------------------------------------------------------------------------------------------
# Reading
# --------------------------------------------------------------------------------------------
class Snapshots:
    """Lazy access to the snapshots of a run file (opens the file on each call)."""

    def __init__(self, path: Path):
        self.path = Path(path)
        with h5py.File(self.path, "r") as f:
            g = f.get("snapshots")
            if g is None:
                self.count, self.field_names, self.units = 0, [], {}
                self.times, self.steps = np.zeros(0), np.zeros(0, dtype=np.int64)
                self.x = self.y = np.zeros(0)
                return
            shape = (int(g.attrs["nx"]), int(g.attrs["ny"]))
            self.field_names = [name for name in g if _is_snapshot_field(g, name, shape)]
            self.units = {n: g[n].attrs["units"] for n in self.field_names}
            self.times = g["time"][()]
            self.steps = g["step"][()]
            self.count = int(self.times.size)
            self.x, self.y = g["x"][()], g["y"][()]
            self.particle_diameter = g["particle_diameter"][()] if "particle_diameter" in g else None

    def __len__(self) -> int:
        return self.count

    def field(self, name: str, index: int | None = None) -> np.ndarray:
        """One field at snapshot ``index`` (nx, ny), or all snapshots (n, nx, ny) when index is None."""
        if name not in self.field_names:
            raise KeyError(f"no snapshot field {name!r}; available: {self.field_names}")
        with h5py.File(self.path, "r") as f:
            ds = f["snapshots"][name]
            return ds[()] if index is None else ds[index]

    def snapshot(self, index: int) -> dict:
        """Snapshot ``index`` as a dict: every field, ``time``, ``step``, ``x``, ``y`` and, when stored,
        ``particle_position`` (n_p, 2) and ``particle_diameter`` (n_p,)."""
        if not -self.count <= index < self.count:
            raise IndexError(f"snapshot {index} out of range (0 … {self.count - 1})")
        with h5py.File(self.path, "r") as f:
            g = f["snapshots"]
            out = {name: g[name][index] for name in self.field_names}
            if "particle_position" in g:
                out["particle_position"] = g["particle_position"][index]
                out["particle_diameter"] = g["particle_diameter"][()]
        out.update(time=float(self.times[index]), step=int(self.steps[index]), x=self.x, y=self.y)
        return out

    def nearest(self, time: float) -> int:
        """Index of the snapshot closest in time to ``time`` [s]."""
        if self.count == 0:
            raise IndexError("the run has no snapshots")
        return int(np.argmin(np.abs(self.times - time)))


@dataclasses.dataclass
class RunData:
    """Everything a run file holds (see the module docstring for units)."""

    time_series: dict[str, np.ndarray]
    units: dict[str, str]
    events: dict[str, float]
    events_normalised: dict[str, float]
    statistics: dict
    config: dict
    provenance: dict[str, str]
    snapshots: Snapshots


def read_time_series(path) -> dict[str, np.ndarray]:
    """The time series of a run file as a dict of arrays (column order kept), e.g. for Parquet."""
    with h5py.File(path, "r") as f:
        if "time_series" not in f:
            return {}
        g = f["time_series"]
        columns = [str(c) for c in g.attrs.get("columns", list(g))]
        return {name: g[name][()] for name in columns}


def read_run(path) -> RunData:
    """Read a run file written by :class:`RunWriter`."""
    path = Path(path)
    with h5py.File(path, "r") as f:
        if f.attrs.get("format") != "mics-run":
            raise ValueError(f"{path} is not a mics run file")
        config = json.loads(f.attrs["config_json"])
        prov = {k: _attribute_python(v) for k, v in f["provenance"].attrs.items()}
        units = {}
        if "time_series" in f:
            units = {name: f["time_series"][name].attrs["units"] for name in f["time_series"]}
        events, events_normalised = {}, {}
        if "events" in f:
            for name, value in f["events"].attrs.items():
                if name in ("time_unit", "units"):
                    continue
                if name.endswith("_normalised"):
                    events_normalised[name[: -len("_normalised")]] = float(value)
                else:
                    events[name] = float(value)
        statistics = {k: _attribute_python(v) for k, v in f["statistics"].attrs.items()} if "statistics" in f else {}
    return RunData(
        time_series=read_time_series(path),
        units=units,
        events=events,
        events_normalised=events_normalised,
        statistics=statistics,
        config=config,
        provenance=prov,
        snapshots=Snapshots(path),
    )
