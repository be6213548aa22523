"""The plots' own layout (viz/plot_layout.py): every title, label, tick label, caption and
legend of every plot inside the figure and clear of the others, for each built-in scene and
for scenes whose numbers are long (a 50 mm ball at 12 km/s) or tiny (0.3 mm at 1.5 km/s)."""

from __future__ import annotations

import itertools

import pytest

from gpm_fields.scene import builtin_scene
from gpm_fields.viz import plot_layout, plots

SCENES = {
    "reference": ("reference", {}),
    "k-one": ("k-one", {}),
    "slow-3kms": ("slow-3kms", {}),
    "steel-on-al": ("steel-on-al", {}),
    "big-fast": ("steel-on-al", {"projectile": {"radius": 50.0}, "impact": {"velocity": 12.0}}),
    "tiny-slow": ("reference", {"projectile": {"radius": 0.3}, "impact": {"velocity": 1.5}}),
}


def _scene(key):
    name, changes = SCENES[key]
    scene = builtin_scene(name)
    return scene.updated(changes) if changes else scene


def _extent(text, renderer):
    if not text.get_visible() or not text.get_text().strip():
        return None
    return text.get_window_extent(renderer)


def _union(boxes):
    from matplotlib.transforms import Bbox

    boxes = [b for b in boxes if b is not None]
    return Bbox.union(boxes) if boxes else None


def _drawn(labels, limits, coordinate):
    """The tick labels inside the view limits (matplotlib draws no others)."""
    low, high = sorted(limits)
    span = (high - low) * 1e-9
    return [t for t in labels if low - span <= t.get_position()[coordinate] <= high + span]


def _items(fig, renderer):
    """(name, box in px) of everything drawn outside the axes' frames, and the frames."""
    items = []
    for i, ax in enumerate(fig.axes):
        items.append((f"axes {i}", ax.get_window_extent(renderer)))
        for what, text in (("title", ax.title), ("x label", ax.xaxis.label), ("y label", ax.yaxis.label)):
            items.append((f"{what} {i}", _extent(text, renderer)))
        items.append(
            (f"x tick labels {i}", _union(_extent(t, renderer) for t in _drawn(ax.get_xticklabels(), ax.get_xlim(), 0)))
        )
        items.append(
            (f"y tick labels {i}", _union(_extent(t, renderer) for t in _drawn(ax.get_yticklabels(), ax.get_ylim(), 1)))
        )
    items += [(f"figure text {t.get_text()[:20]!r}", _extent(t, renderer)) for t in fig.texts]
    items += [(f"figure legend {i}", legend.get_window_extent(renderer)) for i, legend in enumerate(fig.legends)]
    return [(name, box) for name, box in items if box is not None]


def _overlap(a, b, px=0.5):
    return a.x0 < b.x1 - px and b.x0 < a.x1 - px and a.y0 < b.y1 - px and b.y0 < a.y1 - px


@pytest.mark.parametrize("key", SCENES)
def test_every_plot_keeps_its_texts_inside_and_apart(key):
    scene = _scene(key)
    note = plots.borrowed_attenuation(scene)
    for name, build in plots.PLOTS.items():
        fig = build(scene, None)
        if note and name in plots.PRESSURE_PLOTS:
            plots.caption_borrowed(fig, note)
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        width, height = fig.bbox.width, fig.bbox.height
        items = _items(fig, renderer)
        inside = items + [(f"text {t.get_text()[:20]!r}", _extent(t, renderer)) for ax in fig.axes for t in ax.texts]
        for what, box in inside:
            if box is None:
                continue
            assert box.x0 >= -0.5 and box.y0 >= -0.5 and box.x1 <= width + 0.5 and box.y1 <= height + 0.5, (
                name,
                what,
                box.bounds,
                (width, height),
            )
        for (a, box_a), (b, box_b) in itertools.combinations(items, 2):
            assert not _overlap(box_a, box_b), (name, a, b, box_a.bounds, box_b.bounds)


def test_the_layout_is_set_once_without_a_layout_engine():
    fig = plots.axial_pressure(builtin_scene("reference"))
    assert fig.get_layout_engine() is None
    # The legend beside the axes: the axes end left of it.
    fig.canvas.draw()
    legend = fig.legends[0].get_window_extent()
    assert fig.axes[0].get_window_extent().x1 < legend.x0


def test_a_figure_too_small_for_its_texts_is_refused_by_name():
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(0.5, 0.5))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    ax.set_title("a title\non two lines")
    ax.set_xlabel("x (mm)")
    with pytest.raises(ValueError, match="no room left for its axes"):
        plot_layout.lay_out(fig)
