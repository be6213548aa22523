"""The "xdmf" format: an XDMF 3 temporal collection over one HDF5 file (writer and reader).

Layout of ``folder``::

    fields.xdmf   Xdmf Version="3.0": Domain / Grid CollectionType="Temporal"
                  with one Uniform Grid per step (<Time Value="t (µs)"/>);
                  each step's Topology, Geometry and static Attributes point at
                  the same HDF5 datasets, so those are stored once; every
                  HDF5 path is written "fields.h5:/…", relative to the .xdmf,
                  so the folder can be moved and opened from anywhere.
    fields.h5     /mesh/points        (N, 3) float, units="mm"
                  /mesh/cells         (M, n) int64, cell_type=<meshio name>
                  /times              (T,) float64, units="µs"
                  /static/<name>      (N,) static arrays, units=…
                  /step_0000/<name>   (N,) that step's arrays, units=…; the
                  /step_0001/…        group has time=<t> (µs)
                  root attributes: the caller's attributes

ParaView 5.11's File > Open (``OpenDataFile``) picks "Xdmf3ReaderS" for it;
"Xdmf3ReaderT" and the legacy libXdmf 2 "XDMF Reader" read it too, second-
order cells included. Those use XDMF 3's names (Triangle_6, Quadrilateral_8,
Quadrilateral_9, Tetrahedron_10) with VTK's node order, which the XDMF
readers keep.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import ReadError
from ..mesh import Mesh
from .common import (
    CHUNK_BYTES,
    DEFAULT_UNITS,
    GZIP_LEVELS,
    READ_ERRORS,
    WRITABLE_CELLS,
    SeriesData,
    SeriesSize,
    SeriesSpec,
    as_str,
    check_series,
    checked_step,
    conservative,
    format_float,
    plain_value,
    prepare_series,
    step_names,
    time_arrays_for_output,
    writing,
    xml_attribute,
)
from .formats import Format, register_format
from .guard import WriteGuard, guarded_write

if TYPE_CHECKING:  # h5py is imported where it is used: `import gpm_fields` stays light
    import h5py

XDMF_FILE = "fields.xdmf"
HDF5_FILE = "fields.h5"


def write(
    folder: Path,
    mesh: Mesh,
    static: Mapping[str, np.ndarray],
    times: np.ndarray,
    at_time: Callable[[float], Mapping[str, np.ndarray]],
    *,
    units: Mapping[str, str],
    precision: str = "float32",
    compression: str = "zlib",
    attributes: Mapping[str, str | float] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[Path]:
    """Write the fields as ``fields.xdmf`` + ``fields.h5``.

    Parameters are those of :func:`gpm_fields.io.pvd.write`; here
    ``compression`` picks the HDF5 gzip level ("zlib": 4, "lz4": 1, with the
    shuffle filter) or none, and ``attributes`` go to the HDF5 root.

    Returns
    -------
    ``[folder / "fields.xdmf", folder / "fields.h5"]``.

    Raises
    ------
    InputError
        On inputs the format cannot hold.
    WriteError
        When a file cannot be written.
    """
    spec = prepare_series(
        mesh,
        static,
        times,
        units=units,
        precision=precision,
        compression=compression,
        attributes=attributes,
    )
    folder = Path(folder)
    h5_path = folder / HDF5_FILE
    xdmf_path = folder / XDMF_FILE
    groups = step_names(len(spec.times), "step")
    first = time_arrays_for_output(at_time(float(spec.times[0])), spec, 0, None)
    needed = estimate(SeriesSize.of_spec(spec, first))
    with guarded_write(folder, needed, "the XDMF series") as guard:
        with writing("the HDF5 file", h5_path):
            layouts = _write_hdf5(guard, h5_path, spec, groups, first, at_time, progress)
        with writing("the XDMF file", xdmf_path):
            xdmf_path.write_text(xdmf_text(spec, groups, layouts), encoding="utf-8")
    return [xdmf_path, h5_path]


def estimate(size: SeriesSize) -> int:
    """Upper bound of the bytes :func:`write` puts on disk: the mesh and static
    arrays once, each step's arrays, uncompressed, HDF5 object overheads, and
    the XDMF text (one Grid per step repeating the shared references)."""
    n_datasets = 3 + size.n_static + size.n_steps * size.n_step_arrays
    hdf5 = (
        size.points_bytes
        + size.connectivity_bytes
        + size.static_bytes
        + size.n_steps * (size.step_bytes + 8 + 2048)
        + 4096 * n_datasets
    )
    xdmf = size.n_steps * (800 + 320 * (size.n_static + size.n_step_arrays)) + 4096
    return conservative(hdf5 + xdmf)


def _write_hdf5(
    guard: WriteGuard,
    path: Path,
    spec: SeriesSpec,
    groups: list[str],
    first: dict[str, np.ndarray],
    at_time: Callable[[float], Mapping[str, np.ndarray]],
    progress: Callable[[int, int], None] | None,
) -> list[dict[str, ArrayLayout]]:
    """Write the whole HDF5 file (``first``: step 0's arrays, already converted);
    return, per step, the layout of the arrays written for the XDMF text."""
    layouts: list[dict[str, ArrayLayout]] = []
    with guard.hdf5(path) as h5:
        for name, value in spec.attributes.items():
            h5.attrs[name] = value
        points = _dataset(h5, "mesh/points", spec.geometry.points, spec)
        points.attrs["units"] = spec.units["length"]
        cells = _dataset(h5, "mesh/cells", spec.geometry.connectivity, spec)
        cells.attrs["cell_type"] = spec.geometry.kind.meshio_name
        h5.create_dataset("times", data=spec.times).attrs["units"] = spec.units["time"]
        h5.create_group("static")
        for name, values in spec.static.items():
            _dataset(h5, f"static/{name}", values, spec).attrs["units"] = spec.units[name]
        guard.check()
        expected: list[str] | None = None
        for step, (time, group_name) in enumerate(zip(spec.times, groups)):
            arrays = first if step == 0 else time_arrays_for_output(at_time(float(time)), spec, step, expected)
            expected = list(arrays)
            group = h5.create_group(group_name)
            group.attrs["time"] = float(time)
            for name, values in arrays.items():
                _dataset(group, name, values, spec).attrs["units"] = spec.units[name]
            layouts.append({name: ArrayLayout.of(values) for name, values in arrays.items()})
            if progress is not None:
                progress(step + 1, len(spec.times))
            guard.check()
    return layouts


def _dataset(parent: h5py.Group, name: str, values: np.ndarray, spec: SeriesSpec) -> h5py.Dataset:
    """One dataset, gzip-compressed in ~1 MiB chunks unless compression is "none"."""
    level = GZIP_LEVELS.get(spec.compression)
    if level is None or values.nbytes == 0:
        return parent.create_dataset(name, data=values)
    row_bytes = max(1, values.nbytes // max(1, values.shape[0]))
    rows = int(min(values.shape[0], max(1, CHUNK_BYTES // row_bytes)))
    return parent.create_dataset(
        name,
        data=values,
        chunks=(rows, *values.shape[1:]),
        compression="gzip",
        compression_opts=level,
        shuffle=True,
    )


def xdmf_number_type(dtype: np.dtype) -> tuple[str, int]:
    """XDMF's (NumberType, Precision) for a numpy dtype."""
    if dtype.kind == "f":
        return "Float", dtype.itemsize
    if dtype.itemsize == 1:
        return ("Char" if dtype.kind == "i" else "UChar"), 1
    return ("Int" if dtype.kind == "i" else "UInt"), dtype.itemsize


@dataclass(frozen=True)
class ArrayLayout:
    """What the XDMF text says about an HDF5 dataset: its dtype and shape."""

    dtype: np.dtype
    shape: tuple[int, ...]

    @classmethod
    def of(cls, values: np.ndarray) -> ArrayLayout:
        return cls(values.dtype, tuple(values.shape))


def _data_item(values: ArrayLayout | np.ndarray, h5_path: str) -> str:
    number_type, precision = xdmf_number_type(values.dtype)
    dimensions = " ".join(map(str, values.shape))
    return (
        f'<DataItem Dimensions="{dimensions}" NumberType="{number_type}" '
        f'Precision="{precision}" Format="HDF">{HDF5_FILE}:{h5_path}</DataItem>'
    )


def _attribute(name: str, values: ArrayLayout | np.ndarray, h5_path: str) -> str:
    kind = (
        "Scalar" if len(values.shape) == 1 or values.shape[1] == 1 else ("Vector" if values.shape[1] == 3 else "Matrix")
    )
    return (
        f'<Attribute Name={xml_attribute(name)} AttributeType="{kind}" Center="Node">'
        f"{_data_item(values, h5_path)}</Attribute>"
    )


def xdmf_text(spec: SeriesSpec, groups: list[str], layouts: list[dict[str, ArrayLayout]]) -> str:
    """The .xdmf text of the series.

    The mesh and static parts are the same text in every step's Grid; they
    are built once and repeated (a few hundred bytes a step).
    """
    geometry = spec.geometry
    shared = (
        f'        <Topology TopologyType="{geometry.kind.xdmf_name}" '
        f'NumberOfElements="{geometry.n_cells}" NodesPerElement="{geometry.kind.nodes}">'
        f"{_data_item(geometry.connectivity, '/mesh/cells')}</Topology>\n"
        f'        <Geometry GeometryType="XYZ">{_data_item(geometry.points, "/mesh/points")}</Geometry>\n'
        + "".join(f"        {_attribute(name, values, f'/static/{name}')}\n" for name, values in spec.static.items())
    )
    steps = "".join(
        f'      <Grid Name="{group}" GridType="Uniform">\n'
        f'        <Time Value="{format_float(time)}"/>\n'
        + shared
        + "".join(f"        {_attribute(name, values, f'/{group}/{name}')}\n" for name, values in step_layouts.items())
        + "      </Grid>\n"
        for time, group, step_layouts in zip(spec.times, groups, layouts)
    )
    # Units also in the XML, for readers that never open the HDF5 attributes;
    # at Domain level, where XDMF readers skip what they do not use.
    information = "".join(
        f"    <Information Name={xml_attribute('units:' + name)} Value={xml_attribute(unit)}/>\n"
        for name, unit in spec.units.items()
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<Xdmf Version="3.0" xmlns:xi="http://www.w3.org/2001/XInclude">\n'
        "  <Domain>\n"
        + information
        + '    <Grid Name="fields" GridType="Collection" CollectionType="Temporal">\n'
        + steps
        + "    </Grid>\n  </Domain>\n</Xdmf>\n"
    )


# --- reading ------------------------------------------------------------------


def read(folder: Path) -> SeriesData:
    """Read a series written by :func:`write` (h5py; the XDMF text is checked to
    parse and to list as many steps as the HDF5 file holds).

    Raises
    ------
    ReadError
        If fields.xdmf or fields.h5 is missing, truncated or corrupt, or the parts
        disagree (empty times, cell ids outside the points, arrays of the wrong
        length); the message names the file.
    """
    import h5py

    folder = Path(folder)
    xdmf_path, h5_path = folder / XDMF_FILE, folder / HDF5_FILE
    n_grids = _count_xdmf_steps(xdmf_path)
    if not h5_path.is_file():
        raise ReadError(f"{h5_path} is missing ({xdmf_path} refers to it)")
    try:
        with h5py.File(h5_path, "r") as h5:
            points = h5["mesh/points"][()]
            cells = h5["mesh/cells"][()]
            cell_type = as_str(h5["mesh/cells"].attrs["cell_type"])
            times = np.asarray(h5["times"][()], dtype=np.float64)
            units = {
                "length": as_str(h5["mesh/points"].attrs.get("units", DEFAULT_UNITS["length"])),
                "time": as_str(h5["times"].attrs.get("units", DEFAULT_UNITS["time"])),
            }
            static = {}
            for name, dataset in h5["static"].items():
                static[name] = dataset[()]
                units[name] = as_str(dataset.attrs.get("units", ""))
            groups = step_names(max(len(times), 1), "step")
            step_arrays = []
            if times.ndim == 1 and len(times):
                for name, dataset in h5[groups[0]].items():
                    units[name] = as_str(dataset.attrs.get("units", ""))
                    step_arrays.append(name)
            attributes = {name: plain_value(value) for name, value in h5.attrs.items()}
    except READ_ERRORS as error:
        raise ReadError(f"cannot read the fields in {h5_path}: {error}") from error
    if times.ndim == 1 and len(times) and n_grids != len(times):
        raise ReadError(f"{xdmf_path} has {n_grids} time steps but {h5_path} has {len(times)}")
    if cell_type not in WRITABLE_CELLS:
        raise ReadError(f"{h5_path}: unknown cell type {cell_type!r}")
    n_points = int(np.shape(points)[0]) if np.ndim(points) else 0

    def read_step(index: int) -> dict[str, np.ndarray]:
        try:
            with h5py.File(h5_path, "r") as h5:
                arrays = {name: dataset[()] for name, dataset in h5[groups[index]].items()}
        except READ_ERRORS as error:
            raise ReadError(f"cannot read step {index} from {h5_path}: {error}") from error
        return checked_step(h5_path, index, arrays, n_points, step_arrays)

    return check_series(
        SeriesData(
            path=h5_path,
            points=points,
            cell_type=cell_type,
            connectivity=cells,
            static=static,
            times=times,
            units=units,
            attributes=attributes,
            step_arrays=step_arrays,
            read_step=read_step,
        )
    )


def _count_xdmf_steps(path: Path) -> int:
    """Number of step Grids in the temporal collection (also checks the XML parses)."""
    if not path.is_file():
        raise ReadError(f"{path} is missing")
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError, RecursionError) as error:
        raise ReadError(f"cannot read {path}: {error}") from error
    collection = root.find("./Domain/Grid[@CollectionType='Temporal']")
    if collection is None:
        raise ReadError(f"{path} has no temporal collection Grid")
    return len(collection.findall("Grid"))


#: This module's format in the registry (:mod:`gpm_fields.io.formats`).
FORMAT = register_format(
    Format(
        name="xdmf",
        main_file=XDMF_FILE,
        description="XDMF 3 temporal collection over one HDF5 file, mesh and static arrays stored once",
        write=write,
        read=read,
        estimate=estimate,
        files=(XDMF_FILE, HDF5_FILE),
        capabilities=frozenset(
            {"time series", "static stored once", "second-order cells", "paraview 5.11", "paraview 5.12", "default"}
        ),
        read_rank=10,
        paraview_rank=20,
    )
)
