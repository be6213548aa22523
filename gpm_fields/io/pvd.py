"""The "pvd" format: a ParaView collection of one VTU file per output time (writer and reader).

Layout of ``folder``::

    fields.pvd                  VTKFile type="Collection": one
                                <DataSet timestep="t (µs)" part="0" file="fields/fields_0000.vtu"/>
                                per step, paths relative to fields.pvd
    fields/fields_0000.vtu      geometry + static arrays + that step's arrays,
    fields/fields_0001.vtu      TimeValue (µs) and units in FieldData
    …                           (see :mod:`gpm_fields.io.vtu`)
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from pathlib import Path

import numpy as np

from ..errors import ReadError
from ..mesh import Mesh
from .common import (
    DEFAULT_UNITS,
    VOLUME_CELL_BY_VTK_ID,
    SeriesData,
    SeriesSize,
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
from .guard import guarded_write
from .vtu import VtuSeriesWriter

COLLECTION_FILE = "fields.pvd"
STEP_FOLDER = "fields"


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
    """Write the fields as ``fields.pvd`` and one VTU per output time.

    Parameters
    ----------
    folder : existing folder to write into.
    mesh : the mesh (points in mm).
    static : point arrays that do not change with time, name -> (N,) or (N, k).
    times : (T,) output times, µs, strictly increasing.
    at_time : called once per output time t (µs), in order; returns the
        time-dependent point arrays at t (the same names every step, possibly
        none).
    units : unit of every array by name; "length" and "time" default to mm
        and µs.
    precision : float type on disk, "float32" or "float64" (points included);
        integer arrays keep their type, booleans become uint8.
    compression : "zlib", "lz4" or "none".
    attributes : file-level metadata, written to each VTU's FieldData.
    progress : called as ``progress(steps_done, n_steps)`` after each step.

    Returns
    -------
    The files written: fields.pvd first, then the VTUs in time order.

    Raises
    ------
    InputError
        On inputs the format cannot hold (see :func:`prepare_series`).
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
    step_folder = folder / STEP_FOLDER
    step_paths = [step_folder / f"{name}.vtu" for name in step_names(len(spec.times), "fields")]
    first = time_arrays_for_output(at_time(float(spec.times[0])), spec, 0, None)
    needed = estimate(SeriesSize.of_spec(spec, first))
    with guarded_write(folder, needed, "the PVD series") as guard:
        with writing("the VTU folder", step_folder):
            step_folder.mkdir(exist_ok=True)
        writer = VtuSeriesWriter(spec)
        expected: list[str] | None = None
        for step, (time, path) in enumerate(zip(spec.times, step_paths)):
            arrays = first if step == 0 else time_arrays_for_output(at_time(float(time)), spec, step, expected)
            expected = list(arrays)
            with writing("a VTU file", path):
                writer.write_step(path, float(time), arrays)
            if progress is not None:
                progress(step + 1, len(spec.times))
            guard.check()
        collection = folder / COLLECTION_FILE
        with writing("the PVD collection", collection):
            collection.write_text(
                collection_xml(spec.times, [path.relative_to(folder) for path in step_paths]),
                encoding="utf-8",
            )
    return [collection, *step_paths]


def estimate(size: SeriesSize) -> int:
    """Upper bound of the bytes :func:`write` puts on disk: every VTU holds the
    geometry (points, connectivity, offsets, types), the static arrays and its
    step's arrays, uncompressed, plus its XML header."""
    per_file = (
        size.points_bytes
        + size.connectivity_bytes
        + 9 * size.n_cells
        + size.static_bytes
        + size.step_bytes
        + 4096
        + 512 * (size.n_static + size.n_step_arrays)
    )
    return conservative(size.n_steps * (per_file + 200))


def collection_xml(times: np.ndarray, files: list[Path]) -> str:
    """The .pvd text: one DataSet per step, file paths as given (relative)."""
    datasets = "".join(
        f'    <DataSet timestep="{format_float(time)}" group="" part="0" file={xml_attribute(path.as_posix())}/>\n'
        for time, path in zip(times, files)
    )
    return (
        '<?xml version="1.0" encoding="UTF-8"?>\n'
        '<VTKFile type="Collection" version="1.0" byte_order="LittleEndian" header_type="UInt64">\n'
        "  <Collection>\n" + datasets + "  </Collection>\n</VTKFile>\n"
    )


# --- reading ------------------------------------------------------------------

# FieldData entries of a VTU that are the writer's own, not caller attributes.
_VTU_OWN_FIELDS = {"TimeValue", "units", "static_arrays"}


def read(folder: Path) -> SeriesData:
    """Read a series written by :func:`write` (VTK's own XML reader, through pyvista).

    The first VTU gives the mesh, the static arrays, units and attributes; the
    other steps are read when asked for.

    Raises
    ------
    ReadError
        If fields.pvd or a VTU it lists is missing or corrupt, or the parts disagree.
    """
    collection = Path(folder) / COLLECTION_FILE
    times, files = _pvd_datasets(collection)
    missing = [str(path) for path in files if not path.is_file()]
    if missing:
        shown = ", ".join(missing[:3]) + (f" … ({len(missing)} files)" if len(missing) > 3 else "")
        raise ReadError(f"{collection} lists VTU files that are missing: {shown}")
    first = _read_vtu(files[0])
    field_data = first.field_data
    static_names = [str(name) for name in field_data.get("static_arrays", [])]
    units = dict(DEFAULT_UNITS)
    for entry in field_data.get("units", []):
        name, _, unit = str(entry).partition("=")
        units[name] = unit
    attributes = {
        name: plain_value(values[0] if len(values) == 1 else values)
        for name, values in field_data.items()
        if name not in _VTU_OWN_FIELDS
    }
    absent = [name for name in static_names if name not in first.point_data]
    if absent:
        raise ReadError(f"{files[0]}: static arrays {absent} are listed but not stored")
    static = {name: np.asarray(first.point_data[name]) for name in static_names}
    step_arrays = [name for name in first.point_data if name not in static]
    cell_type, connectivity = _single_block(first, files[0])
    n_points = first.n_points

    def read_step(index: int) -> dict[str, np.ndarray]:
        data = first if index == 0 else _read_vtu(files[index])
        if data.n_points != n_points:
            raise ReadError(f"{files[index]}: {data.n_points} points, the first step has {n_points}")
        arrays = {name: np.asarray(data.point_data[name]) for name in data.point_data if name not in static}
        return checked_step(files[index], index, arrays, n_points, step_arrays)

    # The mesh and static arrays come from the first VTU: errors about them name it.
    return check_series(
        SeriesData(
            path=files[0],
            points=np.asarray(first.points),
            cell_type=cell_type,
            connectivity=connectivity,
            static=static,
            times=times,
            units=units,
            attributes=attributes,
            step_arrays=step_arrays,
            read_step=read_step,
        )
    )


def _single_block(grid, path: Path) -> tuple[str, np.ndarray]:
    """The one cell type of a VTU and its (M, n) connectivity."""
    types = np.unique(np.asarray(grid.celltypes))
    if types.size != 1 or int(types[0]) not in VOLUME_CELL_BY_VTK_ID:
        raise ReadError(f"{path}: expected one known cell type, got VTK types {types.tolist()}")
    kind = VOLUME_CELL_BY_VTK_ID[int(types[0])]
    connectivity = np.asarray(grid.cell_connectivity)
    if connectivity.size != grid.n_cells * kind.nodes:
        raise ReadError(f"{path}: {grid.n_cells} {kind.meshio_name} cells but {connectivity.size} node ids")
    return kind.meshio_name, connectivity.reshape(grid.n_cells, kind.nodes)


def _pvd_datasets(path: Path) -> tuple[np.ndarray, list[Path]]:
    """The time steps (µs) of a .pvd and their VTU paths, in time order."""
    try:
        datasets = ET.parse(path).getroot().findall("./Collection/DataSet")
        steps = sorted((float(item.attrib["timestep"]), item.attrib["file"]) for item in datasets)
    except (OSError, ET.ParseError, KeyError, ValueError, RecursionError) as error:
        raise ReadError(f"cannot read {path}: {error}") from error
    if not steps:
        raise ReadError(f"{path} lists no data sets")
    times = [time for time, _ in steps]
    if not np.all(np.isfinite(times)) or np.any(np.diff(times) <= 0):
        raise ReadError(f"{path}: the time steps are not finite and distinct")
    return (
        np.array([time for time, _ in steps], dtype=np.float64),
        [path.parent / file for _, file in steps],
    )


def _read_vtu(path: Path):
    """One VTU through VTK's own reader, its complaints turned into a ReadError
    that quotes the first of them (and nothing printed on stderr)."""
    import pyvista as pv
    from vtkmodules.vtkCommonCore import vtkLogger, vtkOutputWindow, vtkStringOutputWindow
    from vtkmodules.vtkIOXML import vtkXMLUnstructuredGridReader

    if not path.is_file():
        raise ReadError(f"cannot read the VTU file {path}: it is missing")
    reader = vtkXMLUnstructuredGridReader()
    reader.SetFileName(str(path))
    # VTK reports through its output window and logs to stderr: collect, don't print.
    previous, level = vtkOutputWindow.GetInstance(), vtkLogger.GetCurrentVerbosityCutoff()
    collected = vtkStringOutputWindow()
    vtkOutputWindow.SetInstance(collected)
    vtkLogger.SetStderrVerbosity(vtkLogger.VERBOSITY_OFF)
    try:
        succeeded = reader.GetExecutive().Update()
    finally:
        vtkOutputWindow.SetInstance(previous)
        vtkLogger.SetStderrVerbosity(level)
    complaint = _first_vtk_error(collected.GetOutput())
    output = reader.GetOutput()
    if not succeeded or complaint or reader.GetErrorCode() != 0 or output.GetNumberOfPoints() == 0:
        raise ReadError(f"cannot read the VTU file {path}: {complaint or 'no points'}")
    return pv.wrap(output)


def _first_vtk_error(text: str) -> str:
    """The message of VTK's first "ERROR: In FILE, line N / vtkClass (0x…): MESSAGE"."""
    for block in text.split("ERROR:")[1:]:
        lines = [line.strip() for line in block.strip().splitlines() if line.strip()]
        if len(lines) >= 2:
            message = lines[1].split("): ", 1)[-1]
            return message[:200]
    return ""


#: This module's format in the registry (:mod:`gpm_fields.io.formats`).
FORMAT = register_format(
    Format(
        name="pvd",
        main_file=COLLECTION_FILE,
        description="ParaView collection (.pvd) of one binary VTU per output time",
        write=write,
        read=read,
        estimate=estimate,
        files=(COLLECTION_FILE, STEP_FOLDER),
        capabilities=frozenset({"time series", "second-order cells", "paraview 5.11", "paraview 5.12", "default"}),
        read_rank=20,
        paraview_rank=10,
    )
)
