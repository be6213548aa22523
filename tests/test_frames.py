"""What a frame shows (issue 19 item 7): the front as an outline over uncovered colours, the
plate's arrow riding with it, the plate inside the frame, one typeface, and labels that stay
readable and apart at the README's 640×360."""

from __future__ import annotations

import numpy as np
import pytest

import gpm_fields
from gpm_fields.viz import labels, render


@pytest.fixture(scope="module")
def field_context():
    from gpm_fields.pipeline.context import Context
    from gpm_fields.pipeline.registry import run_effects

    scene = gpm_fields.default_scene()
    ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
    run_effects(ctx, ["peak_pressure", "times"])
    return ctx


def renderer(ctx, width=640, height=360, **options):
    return render.FrameRenderer(
        ctx.derived,
        ctx.mesh,
        ctx.static["arrival_time"],
        ctx.static["peak_pressure"],
        ctx.scene.target.thickness,
        ctx.times,
        render.RenderOptions(width=width, height=height, **options),
        caption=labels.caption(ctx.scene, ctx.derived),
    )


def frame(ctx, t, **options):
    r = renderer(ctx, **options)
    try:
        return r.render(t), r
    finally:
        r.close()


def white(image):
    return (image >= 245).all(axis=-1)


@pytest.mark.slow
def test_front_is_an_outline_that_leaves_the_colours_uncovered(field_context):
    """Away from the front's lines, a frame with the front is the frame without it."""
    with_front, _ = frame(field_context, 0.5, show_plate=False)
    without, _ = frame(field_context, 0.5, show_plate=False, show_front=False)
    differs = np.abs(with_front.astype(int) - without.astype(int)).max(axis=-1) > 8
    near_lines = np.zeros_like(differs)
    lines = white(with_front) & ~white(without)
    for dr in range(-3, 4):  # within 3 px of a drawn line (its anti-aliased edge)
        for dc in range(-3, 4):
            near_lines |= np.roll(np.roll(lines, dr, axis=0), dc, axis=1)
    assert lines.sum() > 100  # the outline is drawn
    assert (differs & ~near_lines).mean() < 0.002, (differs & ~near_lines).mean()


def longest_run(mask):
    """(first column, length) of the longest horizontal run of True in any row of ``mask``."""
    best = (0, 0)
    for row in mask:
        edges = np.flatnonzero(np.diff(np.concatenate([[0], row.astype(int), [0]])))
        for a, b in zip(edges[::2], edges[1::2]):
            best = max(best, (int(a), int(b - a)), key=lambda run: run[1])
    return best


@pytest.mark.slow
def test_arrow_rides_with_the_plate(field_context):
    """The white arrow above the ball moves in −x by the plate's displacement V0·Δt."""
    d = field_context.derived
    r = renderer(field_context, 1280, 720)
    try:
        # The band of rows around the arrow's height (y = 1.12 R) above the ball.
        rows = r.world_to_pixel([[0.0, 1.18 * d.radius, 0.0], [0.0, 1.06 * d.radius, 0.0]])[:, 1]
        columns = []
        for t in (0.1, 0.6):
            band = white(r.render(t)[int(rows.min()) : int(rows.max()) + 1])
            start, length = longest_run(band)
            assert length > 40, t  # the arrow's shaft
            columns.append(start + length / 2)
        # The arrow's middle: 0.35 R behind the plate's rear face (x = −V0·t + h), at 1.12 R.
        h = field_context.scene.target.thickness
        middle = [r.world_to_pixel([[-d.v0 * t + h + 0.35 * d.radius, 1.12 * d.radius, 0.0]])[0, 0] for t in (0.1, 0.6)]
    finally:
        r.close()
    assert columns[1] < columns[0] - 100  # it moved left, with the plate
    assert columns == pytest.approx(middle, abs=12)


@pytest.mark.slow
@pytest.mark.parametrize("size", [(1280, 720), (640, 360)])
def test_plate_stays_inside_the_frame(field_context, size):
    ctx = field_context
    d, h = ctx.derived, ctx.scene.target.thickness
    r = renderer(ctx, *size)
    try:
        top = 1.3 * d.radius  # the plate's drawn half-height (plate_extent = 1.3)
        for t in ctx.times:
            corners = [[-d.v0 * t + dx, top, z] for dx in (0.0, h) for z in (0.0, -1.3 * d.radius)]
            rows = r.world_to_pixel(corners)[:, 1]
            assert rows.min() >= 0, (t, rows.min())
    finally:
        r.close()


def _text_properties(r):
    props = []
    props2d = r.renderer.GetViewProps()
    for actor in (props2d.GetItemAsObject(i) for i in range(props2d.GetNumberOfItems())):
        for getter in ("GetTextProperty", "GetTitleTextProperty", "GetLabelTextProperty"):
            if hasattr(actor, getter):
                props.append(getattr(actor, getter)())
    return [p for p in props if p is not None]


def test_every_label_has_one_typeface(field_context):
    r = renderer(field_context)
    try:
        props = _text_properties(r)
        assert len(props) >= 6  # time, speed, caption, plate label, ruler (2), colour bar (2)
        assert {p.GetFontFamilyAsString() for p in props} == {"Arial"}
        assert not any(p.GetBold() or p.GetItalic() for p in props)
    finally:
        r.close()


def test_labels_are_readable_at_640x360(field_context):
    r = renderer(field_context)
    try:
        sizes = [p.GetFontSize() for p in _text_properties(r)]
        assert min(sizes) >= 11, sizes  # px: the plate label was 6 px tall
    finally:
        r.close()


@pytest.mark.slow
def test_colour_bar_title_clears_its_top_label_at_640x360(field_context):
    """Between the title's last text row and the top label's ("90") first one, above the
    colour bar, lies at least one row without text."""
    image, _ = frame(field_context, 1.0)
    h, w = image.shape[:2]
    strip = image[:, int(0.7 * w) :].astype(int)
    coloured = (np.ptp(strip, axis=-1) > 80).any(axis=1)  # rows crossing the colour bar
    bar_top = int(np.flatnonzero(coloured)[0])
    text = ((strip > 150).all(axis=-1) & (np.ptp(strip, axis=-1) < 40)).any(axis=1)
    rows = np.flatnonzero(text[: bar_top + 4])
    groups = np.split(rows, np.flatnonzero(np.diff(rows) > 1) + 1)
    assert len(groups) >= 2, groups  # the title, then the top label: not one merged block


SIZES = [(1280, 720), (640, 360)]  # the sizes the docs' images and the default frames have


def background_only_columns(image):
    """Per column: True where the rows between 12 % and 88 % of the height (the picture, not
    the caption's band at the foot) hold nothing but the background colour."""
    h = image.shape[0]
    picture = image[int(0.12 * h) : int(0.88 * h)].astype(int)
    background = np.array([int(render.BACKGROUND[i : i + 2], 16) for i in (1, 3, 5)])
    return (np.abs(picture - background).max(axis=-1) <= 6).all(axis=0)


@pytest.mark.slow
@pytest.mark.parametrize("camera", render.CAMERAS)
@pytest.mark.parametrize("size", SIZES)
def test_no_third_of_the_frame_is_empty(field_context, size, camera):
    """Ball, plate and colour bar use the frame's width: in neither the left nor the right
    third are most columns background only (at 1280×720 the right third was 63 % empty, a
    gap between the plate and the colour bar, and the left 70 %)."""
    t = float(field_context.times[len(field_context.times) // 2])  # the docs' frame, 0.54 µs
    image, _ = frame(field_context, t, width=size[0], height=size[1], camera=camera)
    empty = background_only_columns(image)
    third = size[0] // 3
    shares = (empty[:third].mean(), empty[-third:].mean())
    assert max(shares) < 0.5, shares


@pytest.mark.slow
@pytest.mark.parametrize("camera", render.CAMERAS)
@pytest.mark.parametrize("size", SIZES)
def test_plate_pixels_lie_inside_the_frame(field_context, size, camera):
    """The plate's pixels (where a frame with the plate differs from one without it) stay
    at least 1 % of the height away from every edge, at the first, middle and last output
    time, for every camera (the `top` camera's plate ran off the top)."""
    ctx = field_context
    options = dict(width=size[0], height=size[1], camera=camera, show_front=False)
    with_plate, without = renderer(ctx, **options), renderer(ctx, show_plate=False, **options)
    margin = max(2, int(0.01 * size[1]))
    try:
        for t in (ctx.times[0], ctx.times[len(ctx.times) // 2], ctx.times[-1]):
            a, b = with_plate.render(float(t)).astype(int), without.render(float(t)).astype(int)
            # The plate and the arrow riding with it, which the plate's frame alone draws.
            rows, columns = np.nonzero(np.abs(a - b).max(axis=-1) > 8)
            assert rows.size > 1000, t  # the plate is drawn
            assert rows.min() >= margin and rows.max() < size[1] - margin, (t, rows.min(), rows.max())
            assert columns.min() >= margin and columns.max() < size[0] - margin, (t, columns.min(), columns.max())
    finally:
        with_plate.close()
        without.close()
