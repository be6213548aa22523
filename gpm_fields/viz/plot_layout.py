"""Margins of the plots' figures, set once from what a figure holds.

matplotlib's constrained layout measures every artist of a figure twice (tick labels,
legends, titles) before the draw that makes the pixels: for the run's six plots that was
0.35 s of their 1.3 s CPU (bench ``default_run_cpu_over_frames``). These figures are plain
grids of axes, so a few numbers place them: the height of each title, label and caption
from its font size and line count, the width of the widest y tick label (measured: it
depends on the data), and the size of a figure legend beside or below the axes (measured:
its labels carry numbers). :func:`lay_out` sets the axes' positions from those and puts the
figure's own texts (``suptitle``, ``supxlabel``) at its edges; the draw then measures
nothing it does not draw.

Sizes are in inches (the figures' unit; 1 in = :data:`~gpm_fields.viz.plots.DPI` px).
"""

from __future__ import annotations

import numpy as np

#: Space between any two things, and between a thing and the figure's edge (in).
PAD = 0.07
#: Space between panels side by side whose inner y tick labels are hidden (in).
PANEL_GAP = 0.15
#: Beyond the axes' right edge, room for half the widest x tick label (in).
RIGHT_TICK_ROOM = 0.2
#: Legends placed beside (right) or below the axes are marked with these group ids.
BESIDE, BELOW = "legend-beside", "legend-below"
_POINTS_PER_INCH = 72.0


def lines_height(fontsize: float, lines: int = 1) -> float:
    """Height (in) of ``lines`` lines of text at ``fontsize`` pt: a line's glyphs span
    ~1.15 em (DejaVu Sans' ascent and descent), each further line adds matplotlib's line
    spacing, 1.2 em."""
    return fontsize / _POINTS_PER_INCH * (1.15 + 1.2 * (lines - 1))


def text_height(text) -> float:
    """Height (in) of a matplotlib ``Text``: its lines at its font size; 0 when it is empty
    or hidden."""
    if text is None or not text.get_visible() or not text.get_text():
        return 0.0
    return lines_height(text.get_fontsize(), text.get_text().count("\n") + 1)


def figure_legend(fig, handles, labels, where: str, **kwargs):
    """A legend of the figure beside the axes (``where = "beside"``: top right) or below them
    (``"below"``: bottom centre), for :func:`lay_out` to make room for."""
    if where not in ("beside", "below"):
        raise ValueError(f"figure_legend: where must be 'beside' or 'below', not {where!r}")
    loc = "upper right" if where == "beside" else "lower center"
    legend = fig.legend(handles, labels, loc=loc, borderaxespad=0.0, **kwargs)
    legend.set_gid(BESIDE if where == "beside" else BELOW)
    return legend


def lay_out(fig) -> None:
    """Place the axes of ``fig`` (a grid from ``Figure.subplots``) and its edge texts so that
    every title, label, tick label, caption and figure legend lies inside the figure and
    none overlaps another. Call it again after adding a caption or a legend."""
    width, height = fig.get_size_inches()
    renderer = fig.canvas.get_renderer()
    grid = fig.axes[0].get_subplotspec().get_gridspec()
    nrows, ncols = grid.get_geometry()
    top_texts = [t for t in fig.texts if t.get_position()[1] > 0.5]
    bottom_texts = [t for t in fig.texts if t.get_position()[1] <= 0.5]

    top = PAD
    for text in top_texts:
        text.set_y(1.0 - top / height)
        text.set_verticalalignment("top")
        top += text_height(text) + PAD
    top += max((_title_room(ax) for ax in fig.axes if _row(ax) == 0), default=0.0)

    bottom = PAD
    for text in bottom_texts:
        text.set_y(bottom / height)
        text.set_verticalalignment("bottom")
        bottom += text_height(text) + PAD
    right = RIGHT_TICK_ROOM
    for legend in fig.legends:
        box = legend.get_window_extent(renderer)
        if legend.get_gid() == BELOW:
            legend.set_bbox_to_anchor((0.5, bottom / height), transform=fig.transFigure)
            bottom += box.height / fig.dpi + PAD
        elif legend.get_gid() == BESIDE:
            legend.set_bbox_to_anchor((1.0 - PAD / width, 1.0 - top / height), transform=fig.transFigure)
            right = max(right, box.width / fig.dpi + 2.0 * PAD)
    bottom += max((_xaxis_room(ax) for ax in fig.axes if _row(ax) == nrows - 1), default=0.0)

    left = PAD + max((_yaxis_room(ax, renderer) for ax in fig.axes if _col(ax) == 0), default=0.0)
    inner_left = max((_yaxis_room(ax, renderer) for ax in fig.axes if _col(ax) > 0), default=0.0)
    inner_title = max((_title_room(ax) for ax in fig.axes if _row(ax) > 0), default=0.0)
    inner_xaxis = max((_xaxis_room(ax) for ax in fig.axes if _row(ax) < nrows - 1), default=0.0)
    _place(fig, (left, right, bottom, top), (width, height), (nrows, ncols), (inner_left, inner_title + inner_xaxis))


def _place(fig, margins, size, shape, inner) -> None:
    """Axes positions from the margins (left, right, bottom, top) and the room each inner
    gap needs (beside, between rows), in inches."""
    (left, right, bottom, top), (width, height), (nrows, ncols) = margins, size, shape
    gap_x = max(PANEL_GAP, inner[0] + PAD)
    gap_y = max(PANEL_GAP, inner[1] + PAD)
    cell_w = (width - left - right - (ncols - 1) * gap_x) / ncols
    cell_h = (height - top - bottom - (nrows - 1) * gap_y) / nrows
    if cell_w <= 0 or cell_h <= 0:
        raise ValueError(f"lay_out: a {width:g} × {height:g} in figure has no room left for its axes")
    fig.subplots_adjust(
        left=left / width,
        right=1.0 - right / width,
        bottom=bottom / height,
        top=1.0 - top / height,
        wspace=gap_x / cell_w,
        hspace=gap_y / cell_h,
    )


def _row(ax) -> int:
    return ax.get_subplotspec().rowspan.start


def _col(ax) -> int:
    return ax.get_subplotspec().colspan.start


def _tick_room(axis) -> float:
    """The ticks' length and the gap to their labels (in)."""
    major = axis.get_major_ticks(1)[0] if axis.get_ticks_position() != "none" else None
    length = major.tick1line.get_markersize() if major is not None else 0.0
    return (length + 3.5) / _POINTS_PER_INCH


def _title_room(ax) -> float:
    """Above the axes: its title and the title's pad (in)."""
    title = text_height(ax.title)
    return title + 6.0 / _POINTS_PER_INCH + PAD if title else 0.0


def _xaxis_room(ax) -> float:
    """Below the axes: the x tick labels (when shown) and the x label (in)."""
    labels = ax.xaxis.get_major_ticks(1)[0].label1
    shown = labels.get_visible() and ax.xaxis.get_visible()
    tick_labels = lines_height(labels.get_fontsize()) + _tick_room(ax.xaxis) if shown else 0.0
    label = text_height(ax.xaxis.label)
    return tick_labels + (label + PAD if label else 0.0)


def _yaxis_room(ax, renderer) -> float:
    """Left of the axes: the widest y tick label (when shown), the ticks and the y label (in)."""
    tick = ax.yaxis.get_major_ticks(1)[0].label1
    room = 0.0
    if tick.get_visible() and ax.yaxis.get_visible():
        low, high = sorted(ax.get_ylim())
        locs = np.asarray(ax.yaxis.get_majorticklocs(), dtype=float)
        span = (high - low) * 1e-9
        shown = locs[(locs >= low - span) & (locs <= high + span)]
        labels = ax.yaxis.get_major_formatter().format_ticks(list(shown))
        prop = tick.get_fontproperties()
        widths = [renderer.get_text_width_height_descent(s, prop, ismath=False)[0] for s in labels]
        room = max(widths, default=0.0) / ax.figure.dpi + _tick_room(ax.yaxis)
    label = text_height(ax.yaxis.label)
    return room + (label + PAD if label else 0.0)
