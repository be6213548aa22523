"""The frames' geometry, built once per run: the projectile cut open through the impact axis
(the section and the half shell z ≤ 0, with the point arrays), the GPM front's outline at a
time t as VTK polylines, and where the camera puts world points in the frame.

Units: mm, µs.
"""

from __future__ import annotations

import math

import numpy as np

from ..mesh.cells import corner_nodes
from . import front


def _faces_array(cells):
    """VTK's flat face array [n, i0, …, n, j0, …] for cells of equal size."""
    cells = np.asarray(cells, dtype=np.int64)
    return np.column_stack([np.full(len(cells), cells.shape[1]), cells]).ravel()


def axisymmetric_section(points_xr, cells):
    """The section z = 0 through the axis: the (x, r) mesh and its mirror image in y.

    Returns (points (2N, 3) mm, cells (2M, n) indices, source (2N,) index of the
    mesh node each point carries the fields of).
    """
    n = points_xr.shape[0]
    upper = np.column_stack([points_xr[:, 0], points_xr[:, 1], np.zeros(n)])
    lower = upper * np.array([1.0, -1.0, 1.0])
    # The mirror image reverses orientation; flip the cells so normals agree.
    mirrored = cells[:, ::-1] + n
    return (
        np.concatenate([upper, lower]),
        np.concatenate([cells, mirrored]),
        np.concatenate([np.arange(n), np.arange(n)]),
    )


def axisymmetric_shell(points_xr, lines, n_around, phi_range=(math.pi, 2.0 * math.pi)):
    """The sphere's surface over ``phi_range`` (default the half z ≤ 0): the mesh's
    surface line segments revolved about x.

    Returns (points mm, quads (M, 4), source index of the mesh node per point).
    """
    nodes, local = np.unique(lines, return_inverse=True)
    local = local.reshape(lines.shape)
    phi = np.linspace(*phi_range, n_around)
    points = front.revolve(points_xr[nodes, 0], points_xr[nodes, 1], phi)
    a = local[:, :1] * n_around + np.arange(n_around - 1)[None, :]
    b = local[:, 1:2] * n_around + np.arange(n_around - 1)[None, :]
    quads = np.stack([a, a + 1, b + 1, b], axis=-1).reshape(-1, 4)
    return points, quads, np.repeat(nodes, n_around)


def _vtk_points(points):
    """A ``vtkPoints`` holding a copy of the points (N, 3) mm."""
    from vtkmodules.util.numpy_support import numpy_to_vtk
    from vtkmodules.vtkCommonCore import vtkPoints

    vtk_points = vtkPoints()
    vtk_points.SetData(numpy_to_vtk(np.asarray(points, dtype=float).reshape(-1, 3), deep=True))
    return vtk_points


def vtk_polydata(points, polys=None, lines=None):
    """A ``vtkPolyData`` of points (N, 3) mm and flat VTK cell arrays ``polys``/``lines``
    ([n, i0, …, n, j0, …]); the points are copied."""
    from vtkmodules.util.numpy_support import numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonDataModel import vtkCellArray, vtkPolyData

    data = vtkPolyData()
    data.SetPoints(_vtk_points(points))
    for flat, setter in ((polys, data.SetPolys), (lines, data.SetLines)):
        if flat is not None:
            cells = vtkCellArray()
            cells.ImportLegacyFormat(numpy_to_vtkIdTypeArray(np.asarray(flat, dtype=np.int64), deep=True))
            setter(cells)
    return data


def add_point_arrays(data, arrays) -> None:
    """Attach the (N,) point arrays ``arrays`` (name -> values) to the VTK dataset ``data``."""
    from vtkmodules.util.numpy_support import numpy_to_vtk

    for name, values in arrays.items():
        array = numpy_to_vtk(np.ascontiguousarray(values, dtype=float), deep=True)
        array.SetName(name)
        data.GetPointData().AddArray(array)


def empty_polydata(names=()):
    """A ``vtkPolyData`` with no points, holding an empty point array per name in ``names``."""
    data = vtk_polydata(np.empty((0, 3)))
    add_point_arrays(data, {name: np.empty(0) for name in names})
    return data


def merged_polydata(parts):
    """The surfaces ``parts`` (``vtkPolyData``) as one, coincident points merged (with their
    point arrays), cells in the order of the parts."""
    from vtkmodules.vtkCommonDataModel import vtkPolyData
    from vtkmodules.vtkFiltersCore import vtkAppendFilter

    append = vtkAppendFilter()
    append.MergePointsOn()
    append.SetTolerance(0.0)
    for part in parts:
        append.AddInputData(part)
    append.Update()
    grid = append.GetOutput()
    merged = vtkPolyData()
    merged.SetPoints(grid.GetPoints())
    merged.SetPolys(grid.GetCells())
    merged.GetPointData().ShallowCopy(grid.GetPointData())
    return merged


def _tetrahedra_grid(points, cells, arrays):
    """A ``vtkUnstructuredGrid`` of tetrahedra (M, 4) over points (N, 3) mm, with point arrays."""
    from vtkmodules.util.numpy_support import numpy_to_vtkIdTypeArray
    from vtkmodules.vtkCommonDataModel import VTK_TETRA, vtkCellArray, vtkUnstructuredGrid

    grid = vtkUnstructuredGrid()
    grid.SetPoints(_vtk_points(points))
    cell_array = vtkCellArray()
    cell_array.ImportLegacyFormat(numpy_to_vtkIdTypeArray(_faces_array(cells), deep=True))
    grid.SetCells(VTK_TETRA, cell_array)
    add_point_arrays(grid, arrays)
    return grid


def _half_space_z_le_0():
    from vtkmodules.vtkCommonDataModel import vtkPlane

    plane = vtkPlane()
    plane.SetNormal(0.0, 0.0, 1.0)
    plane.SetOrigin(0.0, 0.0, 0.0)
    return plane


def _outer_surface(data):
    from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

    surface = vtkDataSetSurfaceFilter()
    surface.SetInputData(data)
    surface.Update()
    return surface.GetOutput()


def _cut_open_ball(grid):
    """The 3D ball's half z ≤ 0: its surface clipped there, and its section z = 0."""
    from vtkmodules.vtkFiltersCore import vtkClipPolyData, vtkCutter

    # Clipping the ball's surface and slicing the ball at z = 0 is several times faster
    # than clipping the volume and extracting the surface of the result.
    clip = vtkClipPolyData()
    clip.SetInputData(_outer_surface(grid))
    clip.SetClipFunction(_half_space_z_le_0())
    clip.SetValue(0.0)
    clip.InsideOutOn()
    clip.Update()
    cut = vtkCutter()
    cut.SetInputData(grid)
    cut.SetCutFunction(_half_space_z_le_0())
    cut.GenerateTrianglesOff()
    cut.Update()
    return _outer_surface(clip.GetOutput()), cut.GetOutput()


def projectile_surfaces(mesh, arrays, n_around=64):
    """The cut-open projectile (half z ≤ 0) as one ``vtkPolyData`` with the point arrays.

    Parameters
    ----------
    mesh : a :class:`gpm_fields.mesh.Mesh` (axisymmetric or 3D), mm.
    arrays : name -> (N,) node array (e.g. arrival_time µs, peak_pressure GPa).
    n_around : points around the half turn of the sphere's surface (axisymmetric only).
    """
    cell_type, cells = mesh.cells[0]
    cells = corner_nodes(cell_type, cells)
    if mesh.kind == "axisymmetric":
        xr = mesh.points[:, :2]
        pts, faces, source = axisymmetric_section(xr, cells)
        section = vtk_polydata(pts, polys=_faces_array(faces))
        line_type, lines = mesh.facets["surface"]
        spts, quads, ssource = axisymmetric_shell(xr, corner_nodes(line_type, lines), n_around)
        shell = vtk_polydata(spts, polys=_faces_array(quads))
        add_point_arrays(section, {name: np.asarray(values)[source] for name, values in arrays.items()})
        add_point_arrays(shell, {name: np.asarray(values)[ssource] for name, values in arrays.items()})
        return merged_polydata([section, shell])
    grid = _tetrahedra_grid(mesh.points, cells, arrays)
    return merged_polydata(list(_cut_open_ball(grid)))


def _project(points, focal, distance, direction, up, right, tan_half, width, height):
    """(columns, rows) px, from the top-left corner, of world points (N, 3) mm seen by a
    perspective camera at ``focal + direction·distance`` looking at ``focal`` (a view angle
    of 2·atan(tan_half) in the height), as VTK projects them."""
    d = points - (focal + direction * distance)
    depth = -(d @ direction)
    columns = width / 2.0 + (d @ right) / (depth * tan_half) * height / 2.0
    rows = height / 2.0 - (d @ up) / (depth * tan_half) * height / 2.0
    return columns, rows


def polylines(lines):
    """One ``vtkPolyData`` of polylines from a list of ((m, 3) points, closed) pairs."""
    lines = [(np.asarray(p, dtype=float), closed) for p, closed in lines if len(p) > 1]
    if not lines:
        return vtk_polydata(np.empty((0, 3)))
    points = np.concatenate([p for p, _ in lines])
    cells, offset = [], 0
    for p, closed in lines:
        ids = np.arange(offset, offset + len(p))
        if closed:
            ids = np.append(ids, offset)
        cells.append(np.concatenate([[len(ids)], ids]))
        offset += len(p)
    return vtk_polydata(points, lines=np.concatenate(cells))


def front_outline(derived, t, lift, n, rims=True):
    """The front's edges at t (µs): its trace on the section (lifted by ``lift`` mm towards
    the camera so the section does not hide it) and (``rims``) its rims on the drawn half of
    the shell (z ≤ 0; across the removed half they would float over the section), as
    ``vtkPolyData`` lines."""
    trace = [(p + np.array([0.0, 0.0, lift]), False) for p in front.section_lines(derived, t, n)]
    half = [(c, False) for c in front.rim_circles(derived, t, n + 1, phi_range=(math.pi, 2.0 * math.pi))]
    return polylines(trace + (half if rims else []))


def box(bounds):
    """The box ``bounds`` (x_min, x_max, y_min, y_max, z_min, z_max) mm as a ``vtkPolyData`` of
    six quads (what ``pyvista.Box`` builds)."""
    from vtkmodules.vtkFiltersSources import vtkTessellatedBoxSource

    source = vtkTessellatedBoxSource()
    source.SetBounds(*(float(b) for b in bounds))
    source.SetLevel(0)
    source.QuadsOn()
    source.Update()
    return source.GetOutput()


def arrow(start, direction, scale, tip_length, tip_radius, shaft_radius, resolution=20):
    """An arrow ``scale`` mm long from ``start`` (mm) along ``direction`` as a ``vtkPolyData``;
    the tip's length and radius and the shaft's radius as fractions of ``scale`` (VTK's arrow,
    placed as ``pyvista.Arrow`` places it: its x axis turned onto ``direction``, its y axis
    kept as near +y as that allows)."""
    from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
    from vtkmodules.vtkFiltersSources import vtkArrowSource

    source = vtkArrowSource()
    source.SetTipLength(tip_length)
    source.SetTipRadius(tip_radius)
    source.SetTipResolution(resolution)
    source.SetShaftRadius(shaft_radius)
    source.SetShaftResolution(resolution)
    source.Update()
    data = source.GetOutput()
    along = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
    near_y = np.array([1.0, 0.0, 0.0]) * -along[1] if abs(along[1]) == 1.0 else np.array([0.0, 1.0, 0.0])
    third = np.cross(along, near_y)
    third /= np.linalg.norm(third)
    rotation = np.column_stack([along, np.cross(third, along), third])
    points = vtk_to_numpy(data.GetPoints().GetData()).astype(float) * scale
    data.GetPoints().SetData(numpy_to_vtk(points @ rotation.T + np.asarray(start, dtype=float), deep=True))
    data.GetPointData().SetNormals(None)  # drawn unlit; the source's normals would not be turned
    return data
