"""One frame of the ``render`` effect: the cut-open projectile and the GPM front at a time t.

Each frame shows the projectile cut open through the impact axis (the half
z ≤ 0 of the revolved axisymmetric result, or of the 3D mesh), coloured by the
peak pressure (GPa) where the front has passed (arrival_time ≤ t) and in a
neutral grey where it has not; the exact GPM front (:mod:`gpm_fields.viz.front`:
its trace on the section and, except in the face-on ``side`` camera, its rims on the
sphere, as white lines only); the target plate, cut the same way and translucent, with
its impact face at x = −V0·t; the impact axis x in mm beneath the ball, an arrow for the
plate's motion; a panel on the right with the time in µs, a colour bar in GPa and the
front speed; a caption (scene, materials, V0, R, h) along the bottom. The camera frames
the ball, the plate and its arrow over the whole animation in the room left of the panel
and above the caption, as large as it allows, and it and the colour
range (0 to P0 rounded up to a round number) stay fixed for the whole animation, so
frames compare directly.

The frames loop, the helper processes and the movie are in :mod:`gpm_fields.viz.animation`;
choosing VTK's off-screen OpenGL in :mod:`gpm_fields.viz.headless`; the cut-open surfaces and
the front's outline in :mod:`gpm_fields.viz.surfaces`; the texts and scales in
:mod:`gpm_fields.viz.labels`; the labels' layout and the camera's framing in
:mod:`gpm_fields.viz.framing`.

Units: mm, µs, km/s, GPa; frame sizes in pixels.
"""

from __future__ import annotations

import functools
import math
import sys
from dataclasses import dataclass

import numpy as np

from .. import signals
from ..child import collector_paused
from ..signals import deferred_signals
from . import front
from .framing import MIN_FONT_PX, SCALAR_BAR_TITLE, Framing  # noqa: F401
from .headless import egl_available, has_display, osmesa_available, select_headless_backend  # noqa: F401
from .labels import _plain_text, _text_size, colour_range, nice_step, time_label
from .matplotlib_import import property_docs_skipped
from .surfaces import arrow, box, empty_polydata, front_outline, projectile_surfaces

CAMERAS = ("iso", "side", "top")
MOVIES = ("mp4", "gif", "none")

#: Colour of projectile material the front has not reached yet, and of the front.
UNSHOCKED_COLOR = "#d0d0d0"
FRONT_COLOR = "white"
PLATE_COLOR = "#8fa7bf"
BACKGROUND = "#20242a"
LABEL_COLOR = "white"

# View direction (from the focal point towards the camera) and view-up, per preset.
# The opened half is z > 0, so every camera sits on the +z side. "iso" (the default) looks
# at the section from 25° towards the impact side and 15° above: the section, where the
# colours are, nearly face-on, and the shell's rim curving away beside it for depth.
_CAMERA_PRESETS = {
    "side": ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0)),
    "iso": ((0.47, 0.27, 1.0), (0.0, 1.0, 0.0)),
    "top": ((-0.25, 1.0, 0.7), (0.0, 1.0, 0.0)),
}
#: Font family of every label (the ruler's included: VTK's axis defaults to bold italic).
FONT_FAMILY = "arial"
PLATE_OPACITY = 0.25

# Lift of lines drawn on the section (as a fraction of R) so that they are not
# hidden by the section surface they lie on (depth-buffer ties).
_LINE_LIFT = 1e-2
# Gap between the cut plate and the section plane (fraction of R) for the same reason.
_PLATE_GAP = 2e-2


#: VTK modules a FrameRenderer and its frames use (the scene, the clip, the sources).
_VTK_MODULES = (
    "vtkmodules.vtkRenderingOpenGL2",
    "vtkmodules.vtkRenderingCore",
    "vtkmodules.vtkRenderingFreeType",
    "vtkmodules.vtkRenderingAnnotation",
    "vtkmodules.vtkFiltersSources",
    "vtkmodules.vtkFiltersCore",
    "vtkmodules.vtkFiltersGeneral",
    "vtkmodules.vtkFiltersGeometry",
    "vtkmodules.vtkCommonDataModel",
    "vtkmodules.util.numpy_support",
    "matplotlib.cm",  # the colour maps
    "gpm_fields.viz.vtk_scene",
)


def preload() -> None:
    """Import what a :class:`FrameRenderer` needs, without opening an OpenGL context: done
    once before frame workers are forked, so that none of them imports it again. Plain VTK
    (and matplotlib's colour maps): not pyvista, whose plotting layer cost every run's parent
    ~0.3 s of CPU more.

    Ctrl-C (and SIGTERM/SIGHUP) wait until the imports are done: VTK's extension modules
    import their dependencies from C, and an interrupt there became an ``ImportError`` or
    a segmentation fault (4 and 6 of 36 interrupts in the first second of a run)."""
    import importlib

    select_headless_backend()
    if all(name in sys.modules for name in _VTK_MODULES):
        return
    # Their objects set the collector off hundreds of times, for no garbage.
    command = signals.installed()
    # matplotlib's colour maps import its artists: their property lists skipped, as for the plots.
    with collector_paused(freeze=command), deferred_signals(), property_docs_skipped(command):
        for name in _VTK_MODULES:
            importlib.import_module(name)


# --- options ------------------------------------------------------------------------------


@dataclass(frozen=True)
class RenderOptions:
    """What the frames look like: the scene's ``[render]`` section.

    width, height : frame size, px.
    camera : "iso", "side" (section face-on) or "top" (from above the plate's path).
    colormap : a matplotlib colour map name for the peak pressure.
    show_front, show_plate, show_edges : draw the front, the plate, the mesh edges.
    fps : movie frames per second (5: the default 21 frames last 4.2 s).
    movie : "mp4" (GIF if ffmpeg is missing), "gif" or "none".
    plate_extent : half-size of the plate in y and z, × R.
    resolution : points along the front's arc (and per half turn around the axis).
    workers : processes rendering the frames (None: every core); does not change a frame.
    """

    width: int = 1280
    height: int = 720
    camera: str = "iso"
    colormap: str = "viridis"
    show_front: bool = True
    show_plate: bool = True
    show_edges: bool = False
    fps: int = 5
    movie: str = "mp4"
    plate_extent: float = 1.3
    resolution: int = 64
    workers: int | None = None

    @classmethod
    def from_scene(cls, scene) -> RenderOptions:
        """The options of a scene's ``[render]`` section (defaults where it has none)."""
        section = scene.to_dict().get("render") or {}
        known = {k: v for k, v in section.items() if k in cls.__dataclass_fields__}
        return cls(**known)


# --- the projectile's cut-open surfaces, built once -------------------------------------------


# --- frames ---------------------------------------------------------------------------------


class FrameRenderer:
    """Renders the frames of one run with a fixed camera and colour range.

    Parameters
    ----------
    derived : the scene's :func:`gpm_fields.derive` result.
    mesh : the projectile mesh (:class:`gpm_fields.mesh.Mesh`, mm).
    arrival_time : (N,) per node, µs; peak_pressure : (N,) per node, GPa.
    thickness : plate thickness, mm.
    times : the output times (µs).
    options : :class:`RenderOptions`.
    caption : a line at the bottom of every frame (materials, V0, R, h: :func:`caption`).

    The camera frames the ball (x in [−2R, 0] mm), so it fills most of the frame; an x axis
    in mm runs beneath it, an arrow beside it shows the plate's motion (−x, at V0), and the
    plate is translucent so it never hides the projectile it passes through (the GPM does
    not deform the projectile).
    """

    def __init__(
        self,
        derived,
        mesh,
        arrival_time,
        peak_pressure,
        thickness,
        times,
        options: RenderOptions = RenderOptions(),
        caption: str = "",
    ):
        preload()
        from vtkmodules.vtkCommonDataModel import vtkPolyData

        from . import vtk_scene

        self.derived, self.options, self.thickness = derived, options, float(thickness)
        self.caption = caption
        self.times = np.asarray(times, dtype=float)
        self.clim, self._n_labels, self._label_format = colour_range(float(derived.p0))
        radius = derived.radius
        self.extent = options.plate_extent * radius
        self.framing = Framing(derived, self.thickness, self.times, options, self.extent, caption)
        self._lift = _LINE_LIFT * radius
        fields = {
            "arrival_time": np.asarray(arrival_time, dtype=float),
            "peak_pressure": np.asarray(peak_pressure, dtype=float),
        }
        self.projectile = projectile_surfaces(mesh, fields, n_around=max(16, options.resolution))
        self.window, self.renderer = vtk_scene.open_window(options.width, options.height, BACKGROUND)
        # The actors are made once; a frame only swaps their data: a clip of the
        # projectile at the front, the new front, the plate's position, the label.
        # Empty parts keep the arrays' names, so the mapper colouring by them stays valid.
        self._empty = empty_polydata(fields)
        self._reached, self._ahead = vtkPolyData(), vtkPolyData()
        self._reached.DeepCopy(self.projectile)
        self._outline = vtkPolyData()
        self._add_projectile()
        self._add_front()
        self._plate = self._add_plate()
        self._add_axis()
        self._add_direction()
        self._label = self._add_labels()
        self._fix_camera()

    def _add_projectile(self) -> None:
        from . import vtk_scene

        o = self.options
        reached = vtk_scene.surface_actor(
            self.renderer, self._reached, line_width=0.5, edge_color="#303030", edges=o.show_edges
        )
        table = vtk_scene.colour_table(o.colormap, self.clim)
        vtk_scene.colour_by(reached, "peak_pressure", table)
        # The title is a text of our own above the bar (_add_labels): VTK's drew it larger than
        # its size below 720 px, so the layout could not reserve room for it.
        self.scalar_bar = vtk_scene.scalar_bar(
            self.renderer, table, self._n_labels, self._label_format, self.framing.px(16), LABEL_COLOR
        )
        self.scalar_bar.GetTitleTextProperty().SetFontSize(self.framing.px(18))
        bar = self.scalar_bar
        for prop in (bar.GetLabelTextProperty(), bar.GetTitleTextProperty(), bar.GetAnnotationTextProperty()):
            _plain_text(prop)
        vtk_scene.surface_actor(
            self.renderer,
            self._ahead,
            color=UNSHOCKED_COLOR,
            line_width=0.5,
            edge_color="#808080",
            edges=o.show_edges,
        )

    def _add_front(self) -> None:
        # An outline only (its trace on the section, its rims on the shell): a surface over
        # the opened half, however faint, veiled the pressure colours it lies over.
        if not self.options.show_front:
            return
        from . import vtk_scene

        vtk_scene.surface_actor(
            self.renderer,
            self._outline,
            color=FRONT_COLOR,
            line_width=max(2.0, 3.0 * self.options.height / 720.0),
            lighting=False,  # white from every camera, not shaded by the lights
        )

    def _add_plate(self):
        if not self.options.show_plate:
            return None
        from . import vtk_scene

        gap = _PLATE_GAP * self.derived.radius
        slab = box(front.plate_bounds(self.derived, 0.0, self.thickness, self.extent, (-self.extent, -gap)))
        return vtk_scene.surface_actor(self.renderer, slab, color=PLATE_COLOR, opacity=PLATE_OPACITY)

    def _add_axis(self) -> None:
        """The impact axis x (mm) as a ruler beneath the ball, ticks on round values, 0 at
        the first contact."""
        from . import vtk_scene

        (low, y, _), end = self.framing.axis_ends()
        step = nice_step(2.0 * self.derived.radius)
        ruler = vtk_scene.ruler(
            self.renderer,
            (low, y, 0.0),
            tuple(end),
            title="x (mm)",
            n_labels=int(round(-low / step)) + 1,
            label_format="%g",
            tick_px=int(round(8 * self.options.height / 720.0)),
            font_factor=0.8,
        )
        ruler.SetRange(low, 0.0)
        ruler.GetProperty().SetColor(0.85, 0.85, 0.85)
        for prop in (ruler.GetTitleTextProperty(), ruler.GetLabelTextProperty()):
            _plain_text(prop)

    def _add_direction(self) -> None:
        """An arrow above the ball, behind the plate's rear face, showing the plate's motion
        (−x at V0); it and its label move with the plate (:meth:`update`)."""
        from . import vtk_scene

        radius = self.derived.radius
        start = np.array([self.thickness + 0.6 * radius, 1.12 * radius, 0.0])
        shape = arrow(start, (-1.0, 0.0, 0.0), 0.5 * radius, tip_length=0.3, tip_radius=0.09, shaft_radius=0.03)
        self._arrow = vtk_scene.surface_actor(self.renderer, shape, color=LABEL_COLOR, lighting=False)
        # A text actor placed in world coordinates (moved in update()): VTK's label mapper
        # copies its points, so it would not move.
        # Above the arrow, ending over its tail: centred, it reached far right of the plate at
        # contact, and the colour bar must clear it there.
        self._arrow_label_at = start + [0.0, 0.08 * radius, 0.0]
        label = self._text(f"plate, V0 = {self.derived.v0:g} km/s", (0, 0), self.framing.px(22))
        label.GetTextProperty().SetJustificationToRight()
        label.GetTextProperty().SetVerticalJustificationToBottom()
        label.GetPositionCoordinate().SetCoordinateSystemToWorld()
        label.GetPositionCoordinate().SetValue(*self._arrow_label_at)
        self._arrow_label = label

    def _text(self, text: str, position, px: int):
        """A label in :data:`FONT_FAMILY`, ``px`` pixels high, at ``position`` (px from the
        bottom-left corner)."""
        from . import vtk_scene

        return vtk_scene.text_actor(self.renderer, text, position, px, LABEL_COLOR, FONT_FAMILY)

    def _add_labels(self):
        at = self.framing.layout
        label = self._text(time_label(0.0), (at["panel_x"], at["time_y"]), at["time_px"])
        self._text(self.framing.speed_text(), (at["panel_x"], at["speed_y"]), at["line_px"])
        self._text(SCALAR_BAR_TITLE, (at["panel_x"], at["title_y"]), at["title_px"])
        width, height = self.options.width, self.options.height
        bar = self.scalar_bar
        bar.GetPositionCoordinate().SetValue(at["panel_x"] / width, at["bar"][0] / height)
        bar.GetPosition2Coordinate().SetValue(self.framing.px(51) / width, (at["bar"][1] - at["bar"][0]) / height)
        if self.caption:
            # On a dark band, so the plate passing behind it never makes it unreadable.
            text = self._text(at["caption"], (at["margin"], at["caption_y"]), at["caption_px"])
            prop = text.GetTextProperty()
            prop.SetBackgroundColor(0.125, 0.141, 0.165)
            prop.SetBackgroundOpacity(0.85)
        return label

    def split_at_front(self, t):
        """The cut-open projectile split at the front: (reached, not yet reached) at t (µs),
        each a ``vtkPolyData``."""
        arrival = self.projectile.GetPointData().GetArray("arrival_time").GetRange()
        if t >= arrival[1]:
            return self.projectile, self._empty
        if t < arrival[0]:
            return self._empty, self.projectile
        clip, surfaces = self._front_clip
        clip.SetValue(float(t))
        for surface in surfaces:
            surface.Update()
        return tuple(surface.GetOutput() for surface in surfaces)

    @functools.cached_property
    def _front_clip(self):
        # A pipeline made once: VTK's table-based clip (arrival_time ≤ t inside, the rest
        # as its clipped output) and the surface of each side, ~3× faster a frame than
        # pyvista's clip_scalar.
        from vtkmodules.vtkFiltersGeneral import vtkTableBasedClipDataSet
        from vtkmodules.vtkFiltersGeometry import vtkDataSetSurfaceFilter

        clip = vtkTableBasedClipDataSet()
        clip.SetInputData(self.projectile)
        clip.SetInputArrayToProcess(0, 0, 0, 0, "arrival_time")  # port 0, connection 0, point data
        clip.InsideOutOn()
        clip.GenerateClippedOutputOn()
        surfaces = []
        for port in (0, 1):
            surface = vtkDataSetSurfaceFilter()
            surface.SetInputConnection(clip.GetOutputPort(port))
            surfaces.append(surface)
        return clip, surfaces

    @property
    def _rims_shown(self) -> bool:
        return self.options.camera != "side"

    def _fix_camera(self) -> None:
        """Frame :meth:`Framing.framed_points` (the ball, the axis, the plate and its arrow over
        the whole animation) in the room the labels leave (:meth:`Framing.layout`: left of the panel,
        above the caption), as large as it allows, centred in it. The same camera for every
        frame."""
        direction, up = _CAMERA_PRESETS[self.options.camera]
        direction = np.asarray(direction, dtype=float) / np.linalg.norm(direction)
        up = np.asarray(up, dtype=float)
        up = up - direction * np.dot(up, direction)
        up /= np.linalg.norm(up)
        right = np.cross(up, direction)
        at = self.framing.layout
        margin = at["margin"]
        room = (margin, margin, at["panel_x"] - margin, self.options.height - at["bottom_band"] - margin)
        # The plate's label ends at its anchor; its width in px.
        label_width = _text_size(self._arrow_label.GetInput(), self.framing.px(22))[0]
        cam = self.renderer.GetActiveCamera()
        axes = (direction, up, right, math.tan(math.radians(cam.GetViewAngle()) / 2.0))
        framing = self.framing
        points, anchors = framing.framed_points(), framing.label_anchors(self._arrow_label_at)
        focal, distance = framing.fit(points, anchors, label_width, axes, room)
        cam.SetFocalPoint(*focal)
        cam.SetPosition(*(focal + direction * distance))
        cam.SetViewUp(*up)
        self.renderer.ResetCameraClippingRange(self.framing.clipping_bounds())

    def update(self, t: float) -> None:
        """Set every actor to time t (µs)."""
        reached, ahead = self.split_at_front(t)
        self._reached.DeepCopy(reached)
        self._ahead.DeepCopy(ahead)
        if self.options.show_front:
            n = self.options.resolution
            # Face-on (side) the rims on the shell behind the section would cross it.
            self._outline.DeepCopy(front_outline(self.derived, t, self._lift, n, rims=self._rims_shown))
        shift = -self.derived.v0 * float(t)
        if self._plate is not None:
            self._plate.SetPosition(shift, 0.0, 0.0)
        # The arrow and its label ride with the plate.
        self._arrow.SetPosition(shift, 0.0, 0.0)
        self._arrow_label.GetPositionCoordinate().SetValue(*(self._arrow_label_at + [shift, 0.0, 0.0]))
        self._label.SetInput(time_label(t))

    def render(self, t: float) -> np.ndarray:
        """The frame at time t (µs) as an (height, width, 3) uint8 image."""
        from . import vtk_scene

        self.update(t)
        self.window.Render()
        return vtk_scene.pixels(self.window)

    def world_to_pixel(self, points) -> np.ndarray:
        """(column, row) pixel positions, from the image's top-left corner, of world points
        (N, 3) in mm, through the fixed camera."""
        from vtkmodules.vtkRenderingCore import vtkCoordinate

        coord = vtkCoordinate()
        coord.SetCoordinateSystemToWorld()
        out = []
        for point in np.atleast_2d(np.asarray(points, dtype=float)):
            coord.SetValue(*point)
            x, y = coord.GetComputedDoubleDisplayValue(self.renderer)
            out.append((x, self.options.height - 1 - y))
        return np.asarray(out)

    def close(self) -> None:
        """Release the window and its OpenGL context."""
        self.window.Finalize()
