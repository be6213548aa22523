"""Tests of gpm_fields.io (pvd, xdmf, vtkhdf) and gpm_fields.io.results.load.

Everything is read back through readers other than our own where one exists:
VTK's (via pyvista) for both formats, meshio's XDMF time-series reader and
h5py for the HDF5 layout.
"""

from __future__ import annotations

import doctest
import inspect
import json
import os
import shutil
from pathlib import Path

import h5py
import meshio
import numpy as np
import pytest
import pyvista as pv
from hypothesis import given, settings
from hypothesis import strategies as st

import gpm_fields.io.results
from gpm_fields.analysis.bench.exports import structured_tetra_mesh
from gpm_fields.errors import InputError, ReadError, WriteError
from gpm_fields.io import FORMATS as REGISTERED
from gpm_fields.io import get_exporter
from gpm_fields.io.results import load
from gpm_fields.io.vtu import BLOCK_SIZE, encode_appended
from gpm_fields.mesh import Mesh
from gpm_fields.mesh.cells import VOLUME_CELLS

UNITS = {
    "arrival_time": "µs",
    "peak_pressure": "GPa",
    "stage": "1",
    "shocked": "1",
    "front_distance": "mm",
}
TIMES = np.array([0.0, 0.125, 0.5, 1.75])  # µs
FORMATS = sorted(REGISTERED)
COMPRESSIONS = ["zlib", "lz4", "none"]


# --- synthetic meshes, VTK node order ----------------------------------------


def _planar(points_xy: list[list[float]]) -> np.ndarray:
    points = np.zeros((len(points_xy), 3))
    points[:, :2] = points_xy
    return points


def mesh_of(cell_type: str) -> Mesh:
    """A mesh of a few cells of one type, built by hand."""
    if cell_type == "triangle":
        points = _planar([[0, 0], [1, 0], [1, 1], [0, 1]])
        return Mesh(points, [("triangle", np.array([[0, 1, 2], [0, 2, 3]]))], "axisymmetric")
    if cell_type == "triangle6":
        points = _planar([[0, 0], [2, 0], [0, 2], [1, 0], [1, 1], [0, 1]])
        return Mesh(points, [("triangle6", np.array([[0, 1, 2, 3, 4, 5]]))], "axisymmetric")
    if cell_type == "quad":
        points = _planar([[0, 0], [1, 0], [2, 0], [0, 1], [1, 1], [2, 1]])
        return Mesh(points, [("quad", np.array([[0, 1, 4, 3], [1, 2, 5, 4]]))], "axisymmetric")
    if cell_type in ("quad8", "quad9"):
        # corners, then mid-edges (01, 12, 23, 30), then the centre for quad9
        xy = [[0, 0], [2, 0], [2, 2], [0, 2], [1, 0], [2, 1], [1, 2], [0, 1], [1, 1]]
        n = 8 if cell_type == "quad8" else 9
        return Mesh(_planar(xy[:n]), [(cell_type, np.arange(n)[None, :])], "axisymmetric")
    if cell_type == "tetra":
        points = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1], [1, 1, 1]], float)
        return Mesh(points, [("tetra", np.array([[0, 1, 2, 3], [1, 2, 3, 4]]))], "3d")
    if cell_type == "tetra10":
        corners = np.array([[0, 0, 0], [2, 0, 0], [0, 2, 0], [0, 0, 2]], float)
        edges = [(0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3)]  # VTK's order
        mids = np.array([(corners[a] + corners[b]) / 2 for a, b in edges])
        return Mesh(np.vstack([corners, mids]), [("tetra10", np.arange(10)[None, :])], "3d")
    raise ValueError(cell_type)


def fields_on(mesh: Mesh):
    """Static arrays, and an at_time giving two time-dependent ones."""
    n = mesh.n_points
    arrival = np.linspace(0.0, 1.5, n)
    static = {
        "arrival_time": arrival,
        "peak_pressure": np.linspace(30.0, 2.5, n) + 1e-3 * np.sin(np.arange(n)),
        "stage": (np.arange(n) % 4).astype(np.int8),
    }

    def at_time(t: float) -> dict[str, np.ndarray]:
        return {
            "shocked": (arrival <= t).astype(np.uint8),
            "front_distance": 6.0 * (t - arrival),
        }

    return static, at_time


def written(values: np.ndarray, precision: str = "float32") -> np.ndarray:
    """What an array should read back as."""
    values = np.asarray(values)
    return values.astype(precision) if values.dtype.kind == "f" else values


def export(fmt, folder, mesh, static, at_time, times=TIMES, **options):
    options.setdefault("units", UNITS)
    return get_exporter(fmt).write(Path(folder), mesh, static, times, at_time, **options)


def vtk_steps(main_file: Path) -> tuple[list[float], list[pv.UnstructuredGrid]]:
    """Every time step of a series as VTK's own reader (through pyvista) gives it."""
    if Path(main_file).suffix == ".vtkhdf":
        return vtkhdf_steps(main_file)
    reader = pv.get_reader(str(main_file))
    steps = []
    for t in reader.time_values:
        reader.set_active_time_value(t)
        data = reader.read()
        while isinstance(data, pv.MultiBlock):
            data = data[0]
        steps.append(data)
    return list(reader.time_values), steps


def vtkhdf_steps(path: Path) -> tuple[list[float], list[pv.UnstructuredGrid]]:
    """Every time step of a VTKHDF file as VTK's vtkHDFReader gives it (pyvista's
    HDFReader has no time steps)."""
    from vtkmodules.vtkCommonExecutionModel import vtkStreamingDemandDrivenPipeline
    from vtkmodules.vtkIOHDF import vtkHDFReader

    reader = vtkHDFReader()
    reader.SetFileName(str(path))
    reader.UpdateInformation()
    info = reader.GetOutputInformation(0)
    times = list(info.Get(vtkStreamingDemandDrivenPipeline.TIME_STEPS()) or [])
    assert reader.GetNumberOfSteps() == len(times)
    steps = []
    for t in times:
        reader.UpdateTimeStep(t)
        steps.append(pv.wrap(reader.GetOutput()).copy())
    return times, steps


def assert_same_mesh(data: pv.UnstructuredGrid, mesh: Mesh) -> None:
    cell_type, connectivity = mesh.cells[0]
    np.testing.assert_allclose(data.points, mesh.points.astype(np.float32), rtol=1e-6)
    assert set(data.celltypes.tolist()) == {VOLUME_CELLS[cell_type].vtk_id}
    np.testing.assert_array_equal(np.asarray(data.cell_connectivity).reshape(connectivity.shape), connectivity)


def assert_arrays_equal(data: pv.UnstructuredGrid, expected: dict[str, np.ndarray]) -> None:
    for name, values in expected.items():
        got = np.asarray(data.point_data[name])
        assert got.dtype == values.dtype, name
        np.testing.assert_array_equal(got, values, err_msg=name)


# --- registry ------------------------------------------------------------------


def test_registry_names_and_error():
    assert set(REGISTERED) == {"pvd", "xdmf", "vtkhdf"}
    assert get_exporter("pvd").main_file == "fields.pvd"
    assert get_exporter("vtkhdf").main_file == "fields.vtkhdf"
    with pytest.raises(InputError, match=r"output\.formats.*'pvd'.*'vtkhdf'.*'xdmf'"):
        get_exporter("vtk")


def test_every_exporter_has_the_same_signature():
    signatures = {str(inspect.signature(exporter.write)) for exporter in REGISTERED.values()}
    assert len(signatures) == 1
    parameters = inspect.signature(REGISTERED["pvd"].write).parameters
    assert list(parameters)[:5] == ["folder", "mesh", "static", "times", "at_time"]
    assert parameters["precision"].default == "float32"
    assert parameters["compression"].default == "zlib"


# --- round trips through VTK's readers -------------------------------------------


@pytest.mark.parametrize("cell_type", sorted(VOLUME_CELLS))
@pytest.mark.parametrize("fmt", FORMATS)
def test_round_trip_through_vtk(tmp_path, fmt, cell_type):
    mesh = mesh_of(cell_type)
    static, at_time = fields_on(mesh)
    files = export(fmt, tmp_path, mesh, static, at_time)
    times, steps = vtk_steps(files[0])
    np.testing.assert_array_equal(times, TIMES)
    for t, data in zip(TIMES, steps):
        assert_same_mesh(data, mesh)
        assert_arrays_equal(data, {name: written(v) for name, v in static.items()})
        assert_arrays_equal(data, {name: written(v) for name, v in at_time(t).items()})


@pytest.mark.parametrize("compression", COMPRESSIONS)
@pytest.mark.parametrize("fmt", FORMATS)
def test_every_compression_is_readable_by_vtk(tmp_path, fmt, compression):
    # ~2e4 nodes: every array spans several compression blocks
    mesh = structured_tetra_mesh(27)
    static, at_time = fields_on(mesh)
    files = export(fmt, tmp_path, mesh, static, at_time, times=TIMES[:2], compression=compression)
    times, steps = vtk_steps(files[0])
    np.testing.assert_array_equal(times, TIMES[:2])
    assert_same_mesh(steps[-1], mesh)
    assert_arrays_equal(steps[-1], {name: written(v) for name, v in at_time(TIMES[1]).items()})
    assert_arrays_equal(steps[-1], {name: written(v) for name, v in static.items()})


@pytest.mark.parametrize("n_points", [BLOCK_SIZE // 4, BLOCK_SIZE // 4 + 1, 2 * BLOCK_SIZE // 12])
@pytest.mark.parametrize("compression", ["zlib", "lz4"])
def test_vtk_reads_arrays_ending_on_a_block_boundary(tmp_path, n_points, compression):
    # float32 arrays of BLOCK_SIZE/4 values fill their last block exactly
    # (header: last partial size 0); one more value starts a partial block.
    points = np.zeros((n_points, 3))
    points[:, 0] = np.arange(n_points)
    points[1::2, 1] = 1.0
    mesh = Mesh(points, [("triangle", np.array([[0, 1, 2]]))], "axisymmetric")
    static = {"arrival_time": np.linspace(0.0, 1.0, n_points)}
    files = export("pvd", tmp_path, mesh, static, lambda t: {}, compression=compression)
    _, steps = vtk_steps(files[0])
    assert_arrays_equal(steps[0], {"arrival_time": written(static["arrival_time"])})
    np.testing.assert_array_equal(steps[0].points, points.astype(np.float32))


@settings(max_examples=40, deadline=None)
@given(
    n_bytes=st.one_of(
        st.integers(0, 3 * BLOCK_SIZE),
        st.sampled_from([BLOCK_SIZE - 1, BLOCK_SIZE, BLOCK_SIZE + 1, 2 * BLOCK_SIZE]),
    ),
    compression=st.sampled_from(["zlib", "none"]),
)
def test_appended_encoding_follows_vtk_block_header(n_bytes, compression):
    import zlib

    raw = np.random.default_rng(n_bytes).integers(0, 4, n_bytes, dtype=np.uint8)
    encoded = encode_appended(raw, compression, level=1)
    if compression == "none":
        assert int(np.frombuffer(encoded[:8], "<u8")[0]) == n_bytes
        assert encoded[8:] == raw.tobytes()
        return
    n_blocks, block_size, last_partial = np.frombuffer(encoded[:24], "<u8")
    assert block_size == BLOCK_SIZE
    assert n_blocks == -(-n_bytes // BLOCK_SIZE)
    assert last_partial == n_bytes % BLOCK_SIZE
    sizes = np.frombuffer(encoded[24 : 24 + 8 * int(n_blocks)], "<u8")
    body = encoded[24 + 8 * int(n_blocks) :]
    assert len(body) == int(sizes.sum())
    bounds = np.concatenate([[0], np.cumsum(sizes)]).astype(int)
    decoded = b"".join(zlib.decompress(body[a:b]) for a, b in zip(bounds[:-1], bounds[1:]))
    assert decoded == raw.tobytes()


def test_float64_precision_is_kept(tmp_path):
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    for fmt in FORMATS:
        (tmp_path / fmt).mkdir()
        files = export(fmt, tmp_path / fmt, mesh, static, at_time, precision="float64")
        _, steps = vtk_steps(files[0])
        assert steps[0].points.dtype == np.float64
        assert_arrays_equal(steps[-1], {n: written(v, "float64") for n, v in static.items()})


def test_booleans_are_written_as_uint8(tmp_path):
    mesh = mesh_of("tetra")
    static, _ = fields_on(mesh)
    files = export("pvd", tmp_path, mesh, static, lambda t: {"shocked": static["arrival_time"] <= t})
    _, steps = vtk_steps(files[0])
    assert steps[-1].point_data["shocked"].dtype == np.uint8


# --- PVD specifics -----------------------------------------------------------------


def test_pvd_layout_time_values_and_units(tmp_path):
    mesh = mesh_of("tetra10")
    static, at_time = fields_on(mesh)
    files = export("pvd", tmp_path, mesh, static, at_time, attributes={"scene": "démo", "v0_km_s": 1.5})
    assert files[0] == tmp_path / "fields.pvd"
    assert [f.relative_to(tmp_path).as_posix() for f in files[1:]] == [
        f"fields/fields_{i:04d}.vtu" for i in range(len(TIMES))
    ]
    text = files[0].read_text(encoding="utf-8")
    assert 'file="fields/fields_0002.vtu"' in text and str(tmp_path) not in text
    for t, vtu in zip(TIMES, files[1:]):
        data = pv.read(vtu)  # a single VTU knows its time and its units
        assert float(data.field_data["TimeValue"][0]) == t
        units = dict(str(entry).split("=", 1) for entry in data.field_data["units"])
        assert units["arrival_time"] == "µs" and units["length"] == "mm" and units["time"] == "µs"
        assert list(data.field_data["static_arrays"]) == list(static)
        assert str(data.field_data["scene"][0]) == "démo"
        assert float(data.field_data["v0_km_s"][0]) == 1.5
    header = files[1].read_bytes()[:4000].decode("utf-8", "replace")
    assert 'header_type="UInt64"' in header and 'compressor="vtkZLibDataCompressor"' in header
    assert '<AppendedData encoding="raw">' in header and 'units="GPa"' in header


def test_pvd_steps_share_their_static_bytes(tmp_path):
    # The cached part (geometry + static arrays) is the same bytes in every
    # VTU; only the header and the step arrays differ.
    mesh = structured_tetra_mesh(8)
    static, at_time = fields_on(mesh)
    files = export("pvd", tmp_path, mesh, static, at_time)
    bodies = [f.read_bytes().split(b'<AppendedData encoding="raw">\n   _', 1)[1] for f in files[1:]]
    shortest = min(map(len, bodies))
    common_prefix = os.path.commonprefix([b[:shortest] for b in bodies])
    assert len(common_prefix) > 0.5 * shortest


# --- XDMF specifics ---------------------------------------------------------------


def test_xdmf_references_are_relative_and_static_written_once(tmp_path):
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    files = export("xdmf", tmp_path, mesh, static, at_time, attributes={"scene": "s1", "v0": 2.0})
    assert files == [tmp_path / "fields.xdmf", tmp_path / "fields.h5"]
    text = files[0].read_text(encoding="utf-8")
    assert str(tmp_path) not in text
    assert text.count("fields.h5:/static/arrival_time") == len(TIMES)
    assert text.count("fields.h5:/mesh/points") == len(TIMES)
    with h5py.File(files[1]) as h5:
        assert sorted(h5["static"]) == sorted(static)
        assert h5["static/peak_pressure"].attrs["units"] == "GPa"
        assert h5["mesh/points"].attrs["units"] == "mm"
        assert h5["times"].attrs["units"] == "µs"
        np.testing.assert_array_equal(h5["times"][()], TIMES)
        assert h5.attrs["scene"] == "s1" and h5.attrs["v0"] == 2.0
        for step, t in enumerate(TIMES):
            group = h5[f"step_{step:04d}"]
            assert sorted(group) == ["front_distance", "shocked"]
            assert group["front_distance"].attrs["units"] == "mm"
            assert group.attrs["time"] == t


def test_xdmf_through_meshio_time_series_reader(tmp_path, monkeypatch):
    mesh = mesh_of("tetra10")
    static, at_time = fields_on(mesh)
    (tmp_path / "out").mkdir()
    files = export("xdmf", tmp_path / "out", mesh, static, at_time)
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    with meshio.xdmf.TimeSeriesReader(files[0]) as reader:
        points, cells = reader.read_points_cells()
        np.testing.assert_allclose(points, mesh.points.astype(np.float32))
        assert cells[0].type == "tetra10"
        np.testing.assert_array_equal(cells[0].data, mesh.cells[0][1])
        assert reader.num_steps == len(TIMES)
        for k, expected_t in enumerate(TIMES):
            t, point_data, _ = reader.read_data(k)
            assert t == expected_t
            for name, values in {**static, **at_time(expected_t)}.items():
                np.testing.assert_array_equal(point_data[name], written(values))


def test_h5_grows_per_step_only_by_the_time_dependent_arrays(tmp_path):
    mesh = structured_tetra_mesh(27)
    static, at_time = fields_on(mesh)
    sizes = {}
    for n_steps in (2, 5):
        folder = tmp_path / str(n_steps)
        folder.mkdir()
        files = export("xdmf", folder, mesh, static, at_time, times=np.linspace(0.0, 1.0, n_steps), compression="none")
        sizes[n_steps] = files[1].stat().st_size
    step_bytes = sum(written(v).nbytes for v in at_time(0.5).values())
    static_bytes = sum(written(v).nbytes for v in static.values())
    growth = sizes[5] - sizes[2]
    assert 3 * step_bytes <= growth < 3 * step_bytes + 3 * 8192  # metadata only beyond the data
    assert growth < 3 * step_bytes + static_bytes / 10


@pytest.mark.parametrize("fmt", FORMATS)
def test_series_opens_after_moving_the_folder_from_another_directory(tmp_path, monkeypatch, fmt):
    mesh = mesh_of("quad9")
    static, at_time = fields_on(mesh)
    first = tmp_path / "first"
    first.mkdir()
    files = export(fmt, first, mesh, static, at_time)
    moved = tmp_path / "somewhere" / "else"
    moved.parent.mkdir()
    shutil.move(str(first), str(moved))
    elsewhere = tmp_path / "cwd"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    main_file = moved / files[0].name
    times, steps = vtk_steps(main_file)
    np.testing.assert_array_equal(times, TIMES)
    assert_same_mesh(steps[-1], mesh)
    assert_arrays_equal(steps[-1], {n: written(v) for n, v in at_time(TIMES[-1]).items()})
    data = pv.read(main_file)
    while isinstance(data, pv.MultiBlock):
        data = data[0]
    assert data.n_points == mesh.n_points
    assert load(moved).static.keys() == static.keys()


# --- edge cases and errors --------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_no_time_dependent_arrays_still_makes_a_series(tmp_path, fmt):
    mesh = mesh_of("triangle6")
    static = {"arrival_time": np.linspace(0.0, 1.0, mesh.n_points)}
    files = export(fmt, tmp_path, mesh, static, lambda t: {}, units={"arrival_time": "µs"})
    times, steps = vtk_steps(files[0])
    np.testing.assert_array_equal(times, TIMES)
    for data in steps:
        assert_arrays_equal(data, {"arrival_time": written(static["arrival_time"])})
    results = load(tmp_path)
    assert results.at(TIMES[1]) == {}


@pytest.mark.parametrize("fmt", FORMATS)
def test_only_time_dependent_arrays(tmp_path, fmt):
    mesh = mesh_of("quad")
    _, at_time = fields_on(mesh)
    files = export(fmt, tmp_path, mesh, {}, at_time)
    _, steps = vtk_steps(files[0])
    assert_arrays_equal(steps[2], {n: written(v) for n, v in at_time(TIMES[2]).items()})


@pytest.mark.parametrize("fmt", FORMATS)
def test_write_error_when_the_folder_is_not_writable(tmp_path, fmt):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    with pytest.raises(WriteError, match="a_file"):
        export(fmt, blocker / "out", mesh, static, at_time)


@pytest.mark.parametrize("fmt", FORMATS)
def test_progress_is_reported_once_per_step(tmp_path, fmt):
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    calls = []
    export(fmt, tmp_path, mesh, static, at_time, progress=lambda done, total: calls.append((done, total)))
    assert calls == [(i + 1, len(TIMES)) for i in range(len(TIMES))]


@pytest.mark.parametrize(
    "change, message",
    [
        ({"precision": "float16"}, "output.precision"),
        ({"compression": "bz2"}, "output.compression"),
        ({"units": {"arrival_time": "µs"}}, "units"),
        ({"static": {"arrival_time": np.zeros(3)}}, "arrival_time"),
        ({"static": {"bad name": np.zeros(5)}}, "bad name"),
        ({"times": np.array([0.0, 0.0])}, "increasing"),
        ({"at_time": lambda t: {"arrival_time": np.zeros(5)}}, "both as static"),
        ({"attributes": {"scene": [1, 2]}}, "scene"),
    ],
)
@pytest.mark.parametrize("fmt", FORMATS)
def test_input_errors_name_the_setting(tmp_path, fmt, change, message):
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    arguments = {"static": static, "at_time": at_time, "times": TIMES, **change}
    with pytest.raises(InputError, match=message):
        export(fmt, tmp_path, mesh, arguments.pop("static"), arguments.pop("at_time"), **arguments)


def test_steps_must_carry_the_same_arrays(tmp_path):
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    changing = lambda t: at_time(t) if t < 0.4 else {}  # noqa: E731
    with pytest.raises(InputError, match="time step 2"):
        export("pvd", tmp_path, mesh, static, changing)


# --- results.load ---------------------------------------------------------------


@pytest.mark.parametrize("fmt", FORMATS)
def test_load_round_trip(tmp_path, fmt):
    mesh = mesh_of("tetra10")
    static, at_time = fields_on(mesh)
    export(fmt, tmp_path, mesh, static, at_time, attributes={"scene": "s1", "v0": 2.0})
    (tmp_path / "summary.json").write_text(json.dumps({"max_pressure_GPa": 30.0}))
    results = load(tmp_path)
    assert results.format == fmt
    np.testing.assert_array_equal(results.times, TIMES)
    assert results.static.keys() == static.keys()
    for name, values in static.items():
        np.testing.assert_array_equal(results.static[name], written(values))
        np.testing.assert_array_equal(results.mesh.point_data[name], written(values))
    assert_same_mesh(results.mesh, mesh)
    assert results.units["peak_pressure"] == "GPa" and results.units["front_distance"] == "mm"
    assert results.units["time"] == "µs" and results.units["length"] == "mm"
    assert results.attributes == {"scene": "s1", "v0": 2.0}
    assert results.summary == {"max_pressure_GPa": 30.0}
    exact = results.at(0.5)  # an output time: the arrays as written
    assert exact.keys() == {"shocked", "front_distance"}
    for name, values in at_time(0.5).items():
        np.testing.assert_array_equal(exact[name], written(values))
    # Between output times without U (no derived.u, no equivalent_speed_km_s):
    # front_distance cannot be computed; the error names the times around t.
    with pytest.raises(InputError, match=r"0\.45 µs.*front_distance.*0\.125 and 0\.5"):
        results.at(0.45)
    results.at(TIMES[-1] * (1 + 1e-9))  # round-off is not "outside"
    with pytest.raises(InputError, match=r"2\.5.*\[0\.0, 1\.75\]"):
        results.at(2.5)


def test_load_without_summary_gives_empty_dict(tmp_path):
    mesh = mesh_of("triangle")
    static, at_time = fields_on(mesh)
    export("xdmf", tmp_path, mesh, static, at_time)
    assert load(tmp_path).summary == {}


def test_load_errors_name_the_path(tmp_path):
    with pytest.raises(ReadError, match="missing"):
        load(tmp_path / "missing")
    with pytest.raises(ReadError, match="holds none of"):
        load(tmp_path)
    mesh = mesh_of("tetra")
    static, at_time = fields_on(mesh)
    for fmt in FORMATS:
        (tmp_path / fmt).mkdir()
        export(fmt, tmp_path / fmt, mesh, static, at_time)
    (tmp_path / "xdmf" / "fields.h5").write_bytes(b"not hdf5")
    with pytest.raises(ReadError, match="fields.h5"):
        load(tmp_path / "xdmf")
    vtu = tmp_path / "pvd" / "fields" / "fields_0000.vtu"
    vtu.write_bytes(vtu.read_bytes()[:200])
    with pytest.raises(ReadError, match="fields_0000.vtu"):
        load(tmp_path / "pvd")


def test_results_docstring_example_runs():
    failures, attempted = doctest.testmod(gpm_fields.io.results, raise_on_error=False)
    assert attempted > 0 and failures == 0


@given(st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=40))
def test_xml_attribute_quotes_as_the_standard_library_does(value):
    from xml.sax.saxutils import quoteattr

    from gpm_fields.io.common import xml_attribute

    assert xml_attribute(value) == quoteattr(value)


def test_xml_attribute_cases():
    from gpm_fields.io.common import xml_attribute

    assert xml_attribute("a<b>&c") == '"a&lt;b&gt;&amp;c"'
    assert xml_attribute('say "hi"') == "'say \"hi\"'"
    assert xml_attribute('it\'s "x"') == '"it\'s &quot;x&quot;"'
    assert xml_attribute("two\nlines\t") == '"two&#10;lines&#9;"'
