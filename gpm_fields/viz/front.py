"""The shock front and the target plate as geometry, straight from the GPM (docs/model.md §0, §3).

Nothing here contours a mesh: the front at time t is the exact arc of the
ellipse x_front(r, t) = −U·t + k·s(r) inside the sphere (:func:`gpm_fields.physics.gpm.front_polyline`),
revolved about the impact axis x into a piece of an ellipsoid; its rims are
circles on the sphere's surface at the central angles β(t) of
:func:`gpm_fields.physics.gpm.rim_angles`. Before tl (or whenever k ≤ 1) the front is a
cap through the axis; for k > 1, between tl and tm, it is a ring with two rims.

The plate is a slab of the target's thickness h whose impact face is at
x = −V0·t, moving in −x: at t = 0 it touches the sphere at the origin, and the
sphere (x ∈ [−2R, 0]) lies on the −x side of the face, so the plate occupies
x ∈ [−V0·t, −V0·t + h].

The builders return plain numpy arrays (points in mm as (N, 3) x, y, z with
r = √(y² + z²); faces as (M, 3) vertex indices); :func:`front_surface` and
:func:`plate_slab` wrap them as ``pyvista.PolyData``, importing pyvista only then (the
frames build their VTK data themselves: :mod:`gpm_fields.viz.surfaces`).
Angles φ around the axis are measured from +y towards +z: y = r·cos φ, z = r·sin φ.
"""

from __future__ import annotations

import math

import numpy as np

from ..physics import gpm

FULL_TURN = (0.0, 2.0 * math.pi)

# A front shorter than this fraction of R (t = 0, the instant of contact) is a point,
# not a surface: no faces are built for it.
_DEGENERATE = 1e-9


def front_arc(derived, t, n=101):
    """The front at time t (µs) in the (x, r) half-plane (mm), from its inner end to its rim.

    Parameters
    ----------
    derived : the scene's :func:`gpm_fields.derive` result (uses radius, v0, u).
    t : time in µs.
    n : number of points along the arc.

    Returns
    -------
    x, r : (n,) arrays in mm, empty when the front is not inside the sphere at t.
        The inner end is on the axis (r = 0) for a cap, on the rear surface for a
        ring (k > 1 between tl and tm); the outer end is on the sphere's surface.
    """
    return gpm.front_polyline(t, derived.radius, derived.v0, derived.u, n)


def has_front(derived, t):
    """True when a front of non-zero extent is inside the sphere at t (µs)."""
    x, r = front_arc(derived, t, 2)
    return x.size > 0 and math.hypot(x[-1] - x[0], r[-1] - r[0]) > _DEGENERATE * derived.radius


def is_ring(derived, t):
    """True when the front at t (µs) has left through the rear pole: a ring with two rims."""
    x, r = front_arc(derived, t, 2)
    return x.size > 0 and r[0] > 0.0


def rim_points(derived, t):
    """The front's rims at t (µs) as (x, r) points (mm) on the sphere's surface.

    Returns an (m, 2) array, m = 0, 1 or 2, from the central angles β of
    :func:`gpm_fields.physics.gpm.rim_angles`: x = R(cos β − 1), r = R·sin β.
    """
    beta = np.asarray(gpm.rim_angles(t, derived.radius, derived.v0, derived.u), dtype=float)
    radius = derived.radius
    return np.column_stack([radius * (np.cos(beta) - 1.0), radius * np.sin(beta)]).reshape(-1, 2)


def revolve(x, r, phi):
    """Points (len(x)·len(phi), 3) in mm of the curve (x, r) revolved to the angles phi (rad).

    Row-major: all angles of the first curve point, then of the second, …
    """
    x, r, phi = (np.asarray(a, dtype=float) for a in (x, r, phi))
    y = np.outer(r, np.cos(phi))
    z = np.outer(r, np.sin(phi))
    return np.column_stack([np.repeat(x, phi.size), y.ravel(), z.ravel()])


def _angles(phi_range, n_around):
    start, stop = phi_range
    closed = math.isclose(stop - start, 2.0 * math.pi)
    # A full turn repeats no angle: the last column wraps to the first.
    return np.linspace(start, stop, n_around, endpoint=not closed), closed


def grid_triangles(n_rows, n_cols, closed):
    """Triangles (M, 3) over an n_rows × n_cols point grid (row-major), two per cell;
    ``closed`` joins the last column to the first."""
    rows = np.arange(n_rows - 1)[:, None]
    cols = np.arange(n_cols if closed else n_cols - 1)[None, :]
    a = rows * n_cols + cols
    b = rows * n_cols + (cols + 1) % n_cols
    c = b + n_cols
    d = a + n_cols
    return np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])


def _collapse_axis_points(points, triangles, r, n_cols):
    """Merge the copies of a curve point on the axis (r = 0) into one vertex and drop
    the triangles that collapse, so the cap has a clean apex."""
    index = np.arange(points.shape[0]).reshape(r.size, n_cols)
    on_axis = r == 0.0
    index[on_axis] = index[on_axis, :1]
    triangles = index.ravel()[triangles]
    keep = (
        (triangles[:, 0] != triangles[:, 1])
        & (triangles[:, 1] != triangles[:, 2])
        & (triangles[:, 0] != triangles[:, 2])
    )
    triangles = triangles[keep]
    used, compact = np.unique(triangles, return_inverse=True)
    return points[used], compact.reshape(-1, 3)


def front_surface_arrays(derived, t, n_arc=64, n_around=128, phi_range=FULL_TURN):
    """The front at time t (µs) as a triangulated surface of revolution.

    Parameters
    ----------
    derived : the scene's :func:`gpm_fields.derive` result.
    t : time in µs.
    n_arc : points along the front's arc (from the axis or inner rim to the outer rim).
    n_around : points around the axis over ``phi_range``.
    phi_range : (start, stop) angles in rad around the x axis; (0, π) is the half with z ≥ 0.

    Returns
    -------
    points : (N, 3) float array, mm; every point lies on the ellipsoid
        x = −U·t + k·s(r) inside (or on) the sphere.
    triangles : (M, 3) int array of point indices. Both are empty when there is no
        front of non-zero extent at t.
    """
    if not has_front(derived, t):
        return np.empty((0, 3)), np.empty((0, 3), dtype=np.int64)
    x, r = front_arc(derived, t, n_arc)
    phi, closed = _angles(phi_range, n_around)
    points = revolve(x, r, phi)
    triangles = grid_triangles(x.size, phi.size, closed)
    return _collapse_axis_points(points, triangles, r, phi.size)


def rim_circles(derived, t, n_around=128, phi_range=FULL_TURN):
    """The front's rims at t (µs) as circles on the sphere's surface.

    Returns a list of 0, 1 or 2 arrays, each (n_around, 3) in mm (closed when
    ``phi_range`` is a full turn: the last point does not repeat the first).
    """
    phi, _ = _angles(phi_range, n_around)
    return [revolve([x], [r], phi) for x, r in rim_points(derived, t)]


def section_lines(derived, t, n=101):
    """The front's trace in the z = 0 plane (the section through the axis), as polylines (mm).

    A cap gives one polyline from the rim at y < 0 through the apex to the rim at
    y > 0; a ring gives two, one per side. Returns a list of (m, 3) arrays.
    """
    x, r = front_arc(derived, t, n)
    if x.size == 0:
        return []
    side = np.column_stack([x, r, np.zeros_like(x)])
    mirror = side * np.array([1.0, -1.0, 1.0])
    if r[0] == 0.0:
        return [np.concatenate([mirror[::-1], side[1:]])]
    return [mirror, side]


def front_wireframe(derived, t, n_meridians=7, n_parallels=3, n=64, phi_range=(0.0, math.pi)):
    """Lines over the front's surface at t (µs) that show its ellipsoidal shape without hiding
    what lies behind it: meridians (the arc revolved to evenly spaced angles over ``phi_range``,
    rad) and parallels (circles of constant r between the arc's ends).

    Returns a list of (m, 3) polylines in mm, every point on the front; empty without a front.
    """
    if not has_front(derived, t):
        return []
    x, r = front_arc(derived, t, n)
    lines = [revolve(x, r, [phi]) for phi in np.linspace(*phi_range, n_meridians)]
    phi = np.linspace(*phi_range, 2 * n)
    for fraction in np.arange(1, n_parallels + 1) / (n_parallels + 1):
        r_k = r[0] + fraction * (r[-1] - r[0])
        x_k = gpm.front_x(r_k, t, derived.radius, derived.v0, derived.u)
        lines.append(revolve([x_k], [r_k], phi))
    return lines


def plate_bounds(derived, t, thickness, extent, z_range=None):
    """The target plate at time t (µs) as an axis-aligned box (mm).

    Parameters
    ----------
    derived : the scene's :func:`gpm_fields.derive` result (uses v0).
    t : time in µs.
    thickness : plate thickness h in mm.
    extent : half-size of the plate in y and z, mm.
    z_range : optional (z_min, z_max) in mm to cut the plate (e.g. (−extent, 0) for a
        cut-away view); default the full (−extent, extent).

    Returns
    -------
    (x_min, x_max, y_min, y_max, z_min, z_max): the impact face is x_min = −V0·t, the
    plate lies on its +x side up to x_max = −V0·t + h (docs/model.md §0: the plate moves
    in −x towards the sphere, which sits at x ≤ 0).
    """
    face = -derived.v0 * float(t)
    z_min, z_max = (-extent, extent) if z_range is None else z_range
    return (face, face + thickness, -extent, extent, z_min, z_max)


def polydata(points, triangles):
    """A ``pyvista.PolyData`` of points (N, 3) and triangles (M, 3); imports pyvista."""
    import pyvista as pv

    if len(triangles) == 0:
        return pv.PolyData()
    faces = np.column_stack([np.full(len(triangles), 3), triangles]).ravel()
    return pv.PolyData(np.asarray(points, dtype=float), faces=faces)


def front_surface(derived, t, resolution=64, phi_range=FULL_TURN):
    """The front at time t (µs) as a ``pyvista.PolyData`` surface (mm).

    ``resolution`` points along the arc and 2·resolution around a full turn (in
    proportion for a part of a turn). The point array ``"r"`` holds each point's
    distance from the axis (mm). Empty when there is no front at t.
    """
    turn = abs(phi_range[1] - phi_range[0]) / (2.0 * math.pi)
    n_around = max(3, int(round(2 * resolution * turn)) + 1)
    points, triangles = front_surface_arrays(derived, t, resolution, n_around, phi_range)
    surface = polydata(points, triangles)
    if surface.n_points:
        surface.point_data["r"] = np.hypot(points[:, 1], points[:, 2])
    return surface


def plate_slab(derived, t, thickness, extent, z_range=None):
    """The target plate at time t (µs) as a ``pyvista.PolyData`` box (mm); see :func:`plate_bounds`."""
    import pyvista as pv

    return pv.Box(bounds=plate_bounds(derived, t, thickness, extent, z_range))
