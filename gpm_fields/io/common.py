"""Checks and conversions shared by the exporters and the readers.

Every exporter takes the same inputs (see :mod:`gpm_fields.io`); this module
turns them into the arrays that go on disk (floats cast to the output precision,
ints kept, little-endian, contiguous) and refuses, with an :class:`InputError`
that names the offending array or setting, anything that would make a file
ParaView cannot read or a series whose steps disagree. On the way back,
:class:`SeriesData` is what every reader returns and :func:`check_series`
refuses, with a :class:`ReadError` naming the file, one whose parts disagree;
:class:`SeriesSize` holds the sizes the free-space estimates follow from.
"""

from __future__ import annotations

import contextlib
import re
from collections.abc import Callable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import InputError, ReadError, WriteError
from ..mesh import Mesh
from ..mesh.cells import WRITABLE_CELLS, CellInfo

#: The writable cells by VTK cell type id, for readers (a user's mesh written back by
#: ``gpm-fields map`` may hold hexahedra, wedges, pyramids or vertices).
VOLUME_CELL_BY_VTK_ID = {cell.vtk_id: cell for cell in WRITABLE_CELLS.values()}

PRECISIONS = ("float32", "float64")
COMPRESSIONS = ("zlib", "lz4", "none")

#: Units of the package, used for the coordinates and the time axis when the
#: caller's ``units`` does not name them.
# HDF5 filter settings shared by the HDF5-based formats (xdmf, vtkhdf). gzip level per
# `compression`: HDF5 has no LZ4 filter without a plugin, so "lz4" (asked for speed) gets
# gzip's fastest level and "zlib" a middle one; both stay within the 1-4 range where gzip is
# still fast.
GZIP_LEVELS = {"zlib": 4, "lz4": 1}

# HDF5 chunks of about this many bytes: large enough that the per-chunk overhead of the
# filter pipeline vanishes, small enough to keep partial reads cheap.
CHUNK_BYTES = 1 << 20

DEFAULT_UNITS = {"length": "mm", "time": "µs"}

#: Names of the FieldData / HDF5 entries the exporters write themselves.
RESERVED_NAMES = frozenset({"TimeValue", "units", "static_arrays", "time", "length"})

# Identifiers only: the names become XML attributes, HDF5 paths and ParaView
# Calculator variables, and all three have their own escaping rules.
_ARRAY_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")


@dataclass(frozen=True)
class Geometry:
    """The mesh as it goes on disk.

    Attributes
    ----------
    points : (N, 3) float array in the output precision, mm.
    connectivity : (M, n) int64 array of node indices.
    kind : the cell type's spellings.
    """

    points: np.ndarray
    connectivity: np.ndarray
    kind: CellInfo

    @property
    def n_points(self) -> int:
        return int(self.points.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.connectivity.shape[0])


@dataclass(frozen=True)
class SeriesSpec:
    """The checked, converted inputs of one export.

    Attributes
    ----------
    geometry : the mesh as written.
    static : name -> point array as written (floats in ``float_dtype``).
    times : (T,) float64 output times, µs, strictly increasing.
    units : name -> unit for every array, plus "length" and "time".
    float_dtype : numpy dtype of every float array written.
    compression : one of :data:`COMPRESSIONS`.
    attributes : file-level metadata, name -> str or float.
    """

    geometry: Geometry
    static: dict[str, np.ndarray]
    times: np.ndarray
    units: dict[str, str]
    float_dtype: np.dtype
    compression: str
    attributes: dict[str, str | float]


def prepare_series(
    mesh: Mesh,
    static: Mapping[str, np.ndarray],
    times: np.ndarray,
    *,
    units: Mapping[str, str],
    precision: str,
    compression: str,
    attributes: Mapping[str, str | float] | None,
) -> SeriesSpec:
    """Check an exporter's inputs and convert the time-independent ones.

    Raises
    ------
    InputError
        On an unknown precision or compression, a mesh the formats cannot
        hold, a badly named or shaped array, a missing unit, or times that are
        not finite and strictly increasing.
    """
    float_dtype = float_dtype_for(precision)
    check_compression(compression)
    geometry = geometry_for_output(mesh, float_dtype)
    written_static = {
        name: point_array_for_output(name, values, geometry.n_points, float_dtype) for name, values in static.items()
    }
    check_array_names(written_static, role="static")
    return SeriesSpec(
        geometry=geometry,
        static=written_static,
        times=output_times(times),
        units=units_with_defaults(units, written_static),
        float_dtype=float_dtype,
        compression=compression,
        attributes=checked_attributes(attributes),
    )


def float_dtype_for(precision: str) -> np.dtype:
    """Little-endian numpy float dtype for an output ``precision`` name."""
    if precision not in PRECISIONS:
        raise InputError(
            f"output.precision: {precision!r} is not allowed; use one of {', '.join(map(repr, PRECISIONS))}"
        )
    return np.dtype(precision).newbyteorder("<")


def check_compression(compression: str) -> None:
    if compression not in COMPRESSIONS:
        raise InputError(
            f"output.compression: {compression!r} is not allowed; use one of {', '.join(map(repr, COMPRESSIONS))}"
        )


def geometry_for_output(mesh: Mesh, float_dtype: np.dtype) -> Geometry:
    """The mesh's points in the output precision and its one cell block as int64."""
    points = np.asarray(mesh.points)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise InputError(f"mesh: points must be a non-empty (N, 3) array, got shape {points.shape}")
    if len(mesh.cells) != 1:
        raise InputError(f"mesh: exactly one block of volume cells is written, got {len(mesh.cells)} blocks")
    cell_type, connectivity = mesh.cells[0]
    if cell_type not in WRITABLE_CELLS:
        raise InputError(
            f"mesh: cell type {cell_type!r} cannot be exported; supported: {', '.join(map(repr, WRITABLE_CELLS))}"
        )
    kind = WRITABLE_CELLS[cell_type]
    connectivity = np.asarray(connectivity)
    if connectivity.ndim != 2 or connectivity.shape[1] != kind.nodes:
        raise InputError(f"mesh: {cell_type} connectivity must be (M, {kind.nodes}), got {connectivity.shape}")
    if connectivity.size and (connectivity.min() < 0 or connectivity.max() >= points.shape[0]):
        raise InputError(f"mesh: {cell_type} connectivity refers to nodes outside 0..{points.shape[0] - 1}")
    return Geometry(
        points=np.ascontiguousarray(points, dtype=float_dtype),
        connectivity=np.ascontiguousarray(connectivity, dtype="<i8"),
        kind=kind,
    )


def point_array_for_output(name: str, values: np.ndarray, n_points: int, float_dtype: np.dtype) -> np.ndarray:
    """One point array as written: floats cast to ``float_dtype``, booleans as
    uint8 (VTK and XDMF have no bool type), other ints kept; little-endian and
    contiguous so its bytes can go to disk as they are."""
    array = np.asarray(values)
    if array.ndim not in (1, 2) or array.shape[0] != n_points:
        raise InputError(f"array {name!r}: expected {n_points} values (one per mesh node), got shape {array.shape}")
    if array.ndim == 2 and array.shape[1] not in (1, 2, 3, 4, 6, 9):
        raise InputError(f"array {name!r}: {array.shape[1]} components per node is not supported")
    if array.dtype == np.bool_:
        array = array.view(np.uint8)
    if array.dtype.kind == "f":
        dtype = float_dtype
    elif array.dtype.kind in "iu":
        dtype = array.dtype.newbyteorder("<")
    else:
        raise InputError(f"array {name!r}: dtype {array.dtype} is neither float nor integer")
    return np.ascontiguousarray(array, dtype=dtype)


def time_arrays_for_output(
    arrays: Mapping[str, np.ndarray], spec: SeriesSpec, step: int, expected: list[str] | None
) -> dict[str, np.ndarray]:
    """The arrays ``at_time`` returned for one step, checked and converted.

    ``expected`` is the list of names of the first step (None for the first
    step itself): every step must carry the same arrays, or ParaView's
    animation would show arrays appearing and vanishing.
    """
    written = {
        name: point_array_for_output(name, values, spec.geometry.n_points, spec.float_dtype)
        for name, values in arrays.items()
    }
    check_array_names(written, role="time-dependent")
    clashes = sorted(set(written) & set(spec.static))
    if clashes:
        raise InputError(f"arrays {clashes} are given both as static and as time-dependent")
    if expected is not None and sorted(written) != sorted(expected):
        raise InputError(
            f"time step {step}: at_time returned arrays {sorted(written)}, but the first step had {sorted(expected)}"
        )
    missing = [name for name in written if name not in spec.units]
    if missing:
        raise InputError(f"units: no unit given for time-dependent arrays {missing}")
    return written


def check_array_names(arrays: Mapping[str, np.ndarray], role: str) -> None:
    for name in arrays:
        if not isinstance(name, str) or not _ARRAY_NAME.match(name):
            raise InputError(f"{role} array name {name!r}: use letters, digits and '_' only, not starting with a digit")
        if name in RESERVED_NAMES:
            raise InputError(f"{role} array name {name!r} is reserved; reserved: {sorted(RESERVED_NAMES)}")


def output_times(times: np.ndarray) -> np.ndarray:
    """The output times as float64 (µs), refusing empty, non-finite or unsorted ones."""
    values = np.asarray(times, dtype=np.float64).reshape(-1)
    if values.size == 0:
        raise InputError("output times: at least one time is needed")
    if not np.all(np.isfinite(values)):
        raise InputError(f"output times: all times must be finite, got {values}")
    if np.any(np.diff(values) <= 0):
        raise InputError("output times: times must be strictly increasing")
    return values


def units_with_defaults(units: Mapping[str, str], static: Mapping[str, np.ndarray]) -> dict[str, str]:
    """The caller's units with the package's length and time units filled in.

    Every static array must have a unit (dimensionless ones use "1" or ""):
    a file whose numbers carry no unit is the one thing this package must
    not write.
    """
    merged = {**DEFAULT_UNITS, **{str(k): str(v) for k, v in units.items()}}
    missing = [name for name in static if name not in merged]
    if missing:
        raise InputError(f"units: no unit given for static arrays {missing}")
    return merged


def checked_attributes(attributes: Mapping[str, str | float] | None) -> dict[str, str | float]:
    """File-level metadata, refusing names and values the formats cannot hold."""
    checked: dict[str, str | float] = {}
    for name, value in (attributes or {}).items():
        if not isinstance(name, str) or not _ARRAY_NAME.match(name) or name in RESERVED_NAMES:
            raise InputError(
                f"attribute name {name!r}: use letters, digits and '_' only and none of {sorted(RESERVED_NAMES)}"
            )
        if isinstance(value, (bool, np.bool_)):
            checked[name] = float(value)
        elif isinstance(value, (int, float, np.integer, np.floating)):
            checked[name] = float(value)
        elif isinstance(value, str):
            checked[name] = value
        else:
            raise InputError(f"attribute {name!r}: value must be a string or a number, got {type(value).__name__}")
    return checked


def step_names(n_steps: int, prefix: str) -> list[str]:
    """``prefix_0000`` … with enough digits that the names sort like the steps."""
    width = max(4, len(str(n_steps - 1)))
    return [f"{prefix}_{index:0{width}d}" for index in range(n_steps)]


def format_float(value: float) -> str:
    """Shortest text that reads back as the same float64."""
    return repr(float(value))


_XML_ESCAPES = {"&": "&amp;", "<": "&lt;", ">": "&gt;", "\n": "&#10;", "\r": "&#13;", "\t": "&#9;"}


def xml_attribute(value: str) -> str:
    """``value`` as a quoted XML attribute value, as ``xml.sax.saxutils.quoteattr`` writes
    it: &, <, > and the line breaks and tabs escaped, in double quotes unless it holds a
    double quote and no single one. Here because importing ``xml.sax.saxutils`` imports
    ``urllib.request`` (with ``http.client``, ``ssl`` and ``email``): ~20–60 ms of every run."""
    text = "".join(_XML_ESCAPES.get(char, char) for char in value)
    if '"' not in text:
        return f'"{text}"'
    if "'" not in text:
        return f"'{text}'"
    return '"' + text.replace('"', "&quot;") + '"'


@contextlib.contextmanager
def writing(what: str, path: Path) -> Iterator[None]:
    """Turn an OSError while writing ``path`` into a WriteError that says what failed."""
    try:
        yield
    except OSError as error:
        reason = error.strerror or str(error)
        raise WriteError(f"cannot write {what} at {path}: {reason}") from error


# --- sizes of what an export writes (for the free-space check) ---------------

#: Headroom on every estimate: file-format overheads not counted one by one
#: (XML headers, HDF5 object headers and chunk indexes, compression headers).
_ESTIMATE_FACTOR = 1.05
_ESTIMATE_FIXED_BYTES = 256 * 1024


@dataclass(frozen=True)
class SeriesSize:
    """The sizes an export's file size follows from, all uncompressed.

    Attributes
    ----------
    n_points, n_cells, nodes_per_cell, n_steps : counts.
    float_bytes : bytes of one float on disk (4 or 8).
    static_bytes : bytes of all static arrays together.
    step_bytes : bytes of one step's time-dependent arrays together.
    n_static, n_step_arrays : how many arrays of each kind.
    """

    n_points: int
    n_cells: int
    nodes_per_cell: int
    n_steps: int
    float_bytes: int
    static_bytes: int
    step_bytes: int
    n_static: int
    n_step_arrays: int

    @property
    def points_bytes(self) -> int:
        return 3 * self.n_points * self.float_bytes

    @property
    def connectivity_bytes(self) -> int:
        return 8 * self.n_cells * self.nodes_per_cell

    @classmethod
    def of_spec(cls, spec: SeriesSpec, step_arrays: Mapping[str, np.ndarray]) -> SeriesSize:
        """Sizes of a checked export whose first step's arrays are ``step_arrays``."""
        return cls(
            n_points=spec.geometry.n_points,
            n_cells=spec.geometry.n_cells,
            nodes_per_cell=spec.geometry.kind.nodes,
            n_steps=len(spec.times),
            float_bytes=spec.float_dtype.itemsize,
            static_bytes=sum(values.nbytes for values in spec.static.values()),
            step_bytes=sum(values.nbytes for values in step_arrays.values()),
            n_static=len(spec.static),
            n_step_arrays=len(step_arrays),
        )


def conservative(n_bytes: float) -> int:
    """An estimate with the headroom every format gets."""
    return int(n_bytes * _ESTIMATE_FACTOR) + _ESTIMATE_FIXED_BYTES


# --- reading a series back ---------------------------------------------------


@dataclass
class SeriesData:
    """A time series as a format's reader returns it (see :func:`check_series`).

    Attributes
    ----------
    path : the format's main file, named in errors.
    points : (N, 3) float, mm.
    cell_type : meshio name of the one cell block.
    connectivity : (M, n) int node indices.
    static : name -> (N,) or (N, k) arrays that do not change with time.
    times : (T,) float64 output times, µs.
    units : unit by array name, plus "length" and "time".
    attributes : file-level metadata.
    step_arrays : names of the time-dependent arrays.
    read_step : index -> that step's time-dependent arrays (read lazily).
    """

    path: Path
    points: np.ndarray
    cell_type: str
    connectivity: np.ndarray
    static: dict[str, np.ndarray]
    times: np.ndarray
    units: dict[str, str]
    attributes: dict[str, object]
    step_arrays: list[str]
    read_step: Callable[[int], dict[str, np.ndarray]]


def check_series(data: SeriesData) -> SeriesData:
    """Refuse, with a :class:`ReadError` naming the file, a series whose parts disagree:
    no or unsorted times, points that are not (N, 3), an unknown cell type, cell ids
    outside the points, static arrays of the wrong length."""
    path = data.path
    times = np.asarray(data.times)
    if times.ndim != 1 or times.size == 0:
        raise ReadError(f"{path}: the output times are empty (shape {times.shape})")
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise ReadError(f"{path}: the output times are not finite and strictly increasing")
    points = np.asarray(data.points)
    if points.ndim != 2 or points.shape[1] != 3 or points.shape[0] == 0:
        raise ReadError(f"{path}: the points must be a non-empty (N, 3) array, got shape {points.shape}")
    if points.dtype.kind != "f" or not np.all(np.isfinite(points)):
        raise ReadError(f"{path}: the points are not all finite floats")
    kind = WRITABLE_CELLS.get(data.cell_type)
    if kind is None:
        raise ReadError(f"{path}: unknown cell type {data.cell_type!r}; known: {', '.join(WRITABLE_CELLS)}")
    cells = np.asarray(data.connectivity)
    if cells.ndim != 2 or cells.shape[1] != kind.nodes or cells.dtype.kind not in "iu":
        raise ReadError(
            f"{path}: {data.cell_type} cells must be an integer (M, {kind.nodes}) array, "
            f"got {cells.dtype} {cells.shape}"
        )
    n_points = points.shape[0]
    if cells.size and (cells.min() < 0 or cells.max() >= n_points):
        raise ReadError(
            f"{path}: cell node ids {int(cells.min())}..{int(cells.max())} are outside the "
            f"{n_points} points (0..{n_points - 1})"
        )
    for name, values in data.static.items():
        check_read_array(path, name, values, n_points, "static array")
    return data


def check_read_array(path: Path, name: str, values: np.ndarray, n_points: int, role: str) -> None:
    """A point array read back must hold one value (or tuple) per point."""
    shape = np.shape(values)
    if len(shape) not in (1, 2) or shape[0] != n_points:
        raise ReadError(f"{path}: {role} {name!r} has shape {shape}, expected {n_points} values (one per point)")


def checked_step(
    data_path: Path, index: int, arrays: Mapping[str, np.ndarray], n_points: int, expected: list[str]
) -> dict[str, np.ndarray]:
    """One step's arrays as read, refused if an array is missing or has the wrong length."""
    missing = [name for name in expected if name not in arrays]
    if missing:
        raise ReadError(f"{data_path}: step {index} lacks the arrays {missing}")
    for name, values in arrays.items():
        check_read_array(data_path, name, values, n_points, f"step {index} array")
    return dict(arrays)


def as_str(value: object) -> str:
    """An HDF5 / VTK string value as a Python str."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def plain_value(value: object) -> str | float | object:
    """A metadata value as a Python str or float where it is one."""
    if isinstance(value, (bytes, str, np.str_)):
        return as_str(value)
    if isinstance(value, (np.floating, np.integer, float, int)):
        return float(value)
    return value


#: What reading a damaged file can raise from h5py, numpy or the XML parser;
#: readers turn these into a ReadError naming the file.
READ_ERRORS = (OSError, KeyError, ValueError, TypeError, IndexError, RuntimeError, RecursionError)
