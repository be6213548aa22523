"""The frames' scene in plain VTK: an off-screen window and renderer, actors for surfaces,
lines and texts, a colour bar, a ruler, and the window's pixels.

Each piece is set up as pyvista's ``Plotter`` (its default theme: a light kit, flat
shading, ambient 0, diffuse 1, specular 0, a 256-colour table from the matplotlib colour
map, dark grey for NaN) set it up for the same call, so the frames look as they did when
pyvista drew them; but a run imports only the VTK modules named here (pyvista and its
plotting layer cost ~0.3 s of CPU in every run's parent). Nothing here opens an OpenGL
context before the first :func:`render`.

Units: sizes in pixels; coordinates in the scene's units (mm).
"""

from __future__ import annotations

import numpy as np

# The OpenGL and FreeType implementations register themselves as VTK's object factories.
import vtkmodules.vtkRenderingFreeType  # noqa: F401
import vtkmodules.vtkRenderingOpenGL2  # noqa: F401
from vtkmodules.util.numpy_support import numpy_to_vtk, vtk_to_numpy
from vtkmodules.vtkCommonCore import vtkLookupTable
from vtkmodules.vtkRenderingAnnotation import vtkAxisActor2D, vtkScalarBarActor
from vtkmodules.vtkRenderingCore import (
    vtkActor,
    vtkLightKit,
    vtkPolyDataMapper,
    vtkRenderer,
    vtkRenderWindow,
    vtkTextActor,
    vtkWindowToImageFilter,
)

#: What pyvista's default theme draws a NaN in ("darkgray").
NAN_COLOR = (169 / 255, 169 / 255, 169 / 255)
#: Entries of a colour table (pyvista's default ``n_colors``).
N_COLORS = 256
#: pyvista's default theme: the shading of every surface.
_SPECULAR_POWER = 100.0


def rgb(color) -> tuple[float, float, float]:
    """(r, g, b) in [0, 1] of a colour name or ``#rrggbb`` (as matplotlib reads it)."""
    from matplotlib.colors import to_rgb

    return tuple(float(c) for c in to_rgb(color))


def open_window(width: int, height: int, background) -> tuple[vtkRenderWindow, vtkRenderer]:
    """An off-screen ``width`` × ``height`` px window and its one renderer: ``background``, no
    multisampling (~10× the frame under llvmpipe), FXAA instead, lit by VTK's light kit with
    both sides of a surface lit."""
    window = vtkRenderWindow()
    window.SetOffScreenRendering(True)
    window.SetSize(width, height)
    window.SetMultiSamples(0)
    window.SetAlphaBitPlanes(False)
    renderer = vtkRenderer()
    renderer.SetBackground(*rgb(background))
    renderer.SetUseFXAA(True)
    renderer.AutomaticLightCreationOff()
    renderer.TwoSidedLightingOn()
    vtkLightKit().AddLightsToRenderer(renderer)
    _light_colours_to_bytes(renderer)
    window.AddRenderer(renderer)
    return window, renderer


def _light_colours_to_bytes(renderer) -> None:
    # pyvista's light kit holds its lights' colours as bytes (the key light's warmth 0.97232
    # became 248/255); the same here, so the surfaces are shaded to the same levels.
    lights = renderer.GetLights()
    lights.InitTraversal()
    for _ in range(lights.GetNumberOfItems()):
        light = lights.GetNextItem()
        colour = [round(c * 255.0) / 255.0 for c in light.GetDiffuseColor()]
        light.SetDiffuseColor(*colour)
        light.SetSpecularColor(*colour)


def colour_table(colormap: str, clim) -> vtkLookupTable:
    """The ``colormap``'s 256 colours over ``clim`` (low, high), taken as pyvista takes them:
    the map sampled at 256 evenly spaced points, × 255, truncated to bytes."""
    import matplotlib

    values = matplotlib.colormaps[colormap](np.linspace(0.0, 1.0, N_COLORS)) * 255
    table = vtkLookupTable()
    table.SetTable(numpy_to_vtk(values.astype(np.uint8)))
    table.SetNanColor(*NAN_COLOR, 1.0)
    table.SetRange(*clim)
    return table


def surface_actor(
    renderer, data, color=None, opacity=1.0, lighting=True, line_width=1.0, edge_color="black", edges=False
):
    """An actor drawing the polydata ``data`` in one ``color`` (or, when ``color`` is None,
    coloured through a table set with :func:`colour_by`); flat shaded; ``edges`` draws the
    cells' edges in ``edge_color``."""
    mapper = vtkPolyDataMapper()
    mapper.SetInputData(data)
    mapper.SetScalarVisibility(color is None)
    mapper.InterpolateScalarsBeforeMappingOn()
    actor = vtkActor()
    actor.SetMapper(mapper)
    prop = actor.GetProperty()
    prop.SetInterpolationToFlat()
    prop.SetAmbient(0.0)
    prop.SetDiffuse(1.0)
    prop.SetSpecular(0.0)
    prop.SetSpecularPower(_SPECULAR_POWER)
    prop.SetColor(*(rgb(color) if color is not None else (1.0, 1.0, 1.0)))
    prop.SetOpacity(opacity)
    prop.SetLighting(lighting)
    prop.SetLineWidth(line_width)
    prop.SetPointSize(5.0)
    prop.SetEdgeColor(*rgb(edge_color))
    prop.SetEdgeVisibility(edges)
    renderer.AddActor(actor)
    return actor


def colour_by(actor, array: str, table: vtkLookupTable) -> None:
    """Colour ``actor``'s surface by its point array ``array`` through ``table`` (over the
    table's range, interpolated across each cell before the table is applied)."""
    mapper = actor.GetMapper()
    mapper.SetLookupTable(table)
    mapper.SetScalarRange(table.GetRange())
    mapper.SetScalarModeToUsePointFieldData()
    mapper.SelectColorArray(array)
    mapper.SetColorModeToMapScalars()
    mapper.ScalarVisibilityOn()


def text_actor(renderer, text: str, position, px: int, color, family: str = "arial") -> vtkTextActor:
    """A text ``px`` pixels high at ``position`` (px from the bottom-left corner) in ``color``."""
    actor = vtkTextActor()
    actor.SetInput(text)
    actor.SetPosition(*position)
    prop = actor.GetTextProperty()
    prop.SetColor(*rgb(color))
    prop.SetFontFamilyAsString(family.capitalize())
    prop.SetFontSize(px)
    prop.ShadowOff()
    prop.SetOrientation(0.0)
    actor.SetPickable(False)
    renderer.AddViewProp(actor)
    return actor


def scalar_bar(renderer, table, n_labels: int, label_format: str, label_px: int, color) -> vtkScalarBarActor:
    """A vertical colour bar of ``table`` with ``n_labels`` labels in ``label_format`` (printf),
    ``label_px`` pixels high, no title, no tick marks' frame; place it with its position
    coordinates."""
    bar = vtkScalarBarActor()
    bar.SetLookupTable(table)
    bar.SetMaximumNumberOfColors(N_COLORS)
    bar.SetNumberOfLabels(n_labels)
    bar.SetLabelFormat(label_format)
    bar.SetOrientationToVertical()
    bar.SetTitle("")
    bar.UnconstrainedFontSizeOn()
    bar.UseOpacityOn()
    for prop in (bar.GetLabelTextProperty(), bar.GetTitleTextProperty(), bar.GetAnnotationTextProperty()):
        prop.SetColor(*rgb(color))
        prop.SetFontSize(label_px)
    bar.GetTitleTextProperty().SetJustificationToCentered()
    bar.GetPositionCoordinate().SetCoordinateSystemToNormalizedViewport()
    bar.SetPickable(False)
    renderer.AddViewProp(bar)
    return bar


def ruler(renderer, start, end, title: str, n_labels: int, label_format: str, tick_px: int, font_factor: float):
    """An axis drawn between the world points ``start`` and ``end`` with ``n_labels`` labels
    (no adjusting to round values) in ``label_format``, ticks ``tick_px`` pixels long; set its
    range with ``SetRange``."""
    axis = vtkAxisActor2D()
    for coordinate, point in ((axis.GetPositionCoordinate(), start), (axis.GetPosition2Coordinate(), end)):
        coordinate.SetCoordinateSystemToWorld()
        coordinate.SetReferenceCoordinate(None)
        coordinate.SetValue(*(float(v) for v in point))
    axis.SetTitle(title)
    axis.SetFontFactor(font_factor)
    axis.SetLabelFactor(1.0)
    axis.AdjustLabelsOff()
    axis.SetNumberOfLabels(n_labels)
    axis.SetLabelFormat(label_format)
    axis.SetNumberOfMinorTicks(0)
    axis.SetTickLength(tick_px)
    axis.SetMinorTickLength(3)
    axis.SetTickOffset(2)
    axis.SetPickable(False)
    renderer.AddViewProp(axis)
    return axis


def pixels(window) -> np.ndarray:
    """The window's last rendered image as (height, width, 3) uint8, top row first (the front
    buffer: what the last render displayed, as pyvista's screenshot reads it)."""
    grab = vtkWindowToImageFilter()
    grab.SetInput(window)
    grab.FixBoundaryOn()
    grab.ShouldRerenderOff()
    grab.SetInputBufferTypeToRGB()
    grab.ReadFrontBufferOn()
    grab.Update()
    image = grab.GetOutput()
    width, height, _ = image.GetDimensions()
    flat = vtk_to_numpy(image.GetPointData().GetScalars())
    return np.ascontiguousarray(flat.reshape(height, width, -1)[::-1])
