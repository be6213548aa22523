"""The ``plots`` effect: the paper's figures drawn from the model, beside the paper's data.

Six PNGs in ``plots/`` (Wen, Chen, Di 2019):

- ``jim_velocities.png`` (Fig 2): the JIM's collision-point speeds vAT, vAP and the
  target's shock speed UST against time, with the critical time t0;
- ``fronts_by_velocity.png`` (Fig 5): the fronts at 0.5 µs for V0 = 3, 4, 5, 6 km/s;
- ``pressure_along_front.png`` (Fig 7): pressure against r along the front at
  0.1 … 0.8 µs, by the scene's lateral law;
- ``axial_pressure.png`` (Fig 8): the on-axis law P_ax(d) and the front on the axis
  (x = −U·t) at several times;
- ``attenuation_fit.png`` (Fig 10): ΔP against P0, Table 2 and its least-squares fit;
- ``front_speed.png`` (Fig 11, Table 3): the front's depth and speed against time for
  each equivalent-speed choice, beside the SPH values.

Figs 2, 7 and 8 are of the scene itself. Figs 5, 10 and 11 are of the paper's
Al–Al reference (R = 4.8 mm, V0 = 6.7 km/s, target 2.2 mm) when the scene is
Al–Al (``al-paper`` on ``al-paper``), with the scene's model settings; for other
materials they show the scene's own model curves and say in the title that the
paper's data (Al–Al) are not shown. Times of the paper's figures are for
R = 4.8 mm; for another radius they are scaled by R/4.8 mm (the GPM is
self-similar in R).

matplotlib is used through ``Figure`` + ``FigureCanvasAgg`` (no pyplot, no global
backend switch). Units: mm, µs, km/s, GPa.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..model import borrowed_attenuation, derive, jim_table
from ..physics import attenuation, reference
from ..physics.fit import fit_attenuation
from ..scene import PAPER_MATERIAL
from . import front
from .plot_layout import figure_legend, lay_out

PLOTS_FOLDER = "plots"
FIGSIZE = (8.0, 5.0)  # inches
DPI = 100
#: zlib level of the plots' PNGs (:func:`save`).
PNG_LEVEL = 3
PAPER_FRONT_TIME_US = 0.5  # Fig 5
PAPER_FIG5_VELOCITIES = (3.0, 4.0, 5.0, 6.0)  # km/s
PAPER_FIG7_TIMES_US = tuple(np.round(np.arange(1, 9) * 0.1, 1))
PAPER_FIG8_TIMES_US = tuple(np.round(np.arange(1, 11) * 0.1, 1))
PAPER_THICKNESS_MM = 2.2
#: Smallest font (pt) of text inside the figures (Fig 5's numbers were 7 pt).
ANNOTATION_PT = 9
#: Width (in) a 9 pt caption character takes, with room to spare (DejaVu Sans averages ~0.06 in).
CAPTION_CHAR_IN = 0.075

_SPEED_STYLES = {"average": "-", "hugoniot": "-.", "given": "--"}


# --- which case a figure is drawn for ----------------------------------------------------------


def is_paper_pair(scene) -> bool:
    """True for the paper's Al–Al: al-paper on al-paper."""
    return (scene.projectile.material, scene.target.material) == (PAPER_MATERIAL, PAPER_MATERIAL)


def is_reference_case(scene) -> bool:
    """True when the scene is the paper's reference: Al–Al, R = 4.8 mm, V0 = 6.7 km/s."""
    return (
        is_paper_pair(scene)
        and np.isclose(scene.projectile.radius, reference.REFERENCE_RADIUS_MM)
        and np.isclose(scene.impact.velocity, reference.REFERENCE_VELOCITY_KMS)
    )


@dataclass(frozen=True)
class Case:
    """The scene a paper figure is drawn for, and how its title says so."""

    scene: object
    paper_data: bool  # the paper's data apply (Al–Al)
    note: str


def paper_case(scene) -> Case:
    """Figs 5, 10, 11: the paper's reference for an Al–Al scene (with the scene's model
    settings), else the scene itself."""
    if is_paper_pair(scene):
        ref = scene.updated(
            {
                "projectile": {"radius": reference.REFERENCE_RADIUS_MM},
                "impact": {"velocity": reference.REFERENCE_VELOCITY_KMS},
                "target": {"thickness": PAPER_THICKNESS_MM},
            }
        )
        return Case(ref, True, "paper's Al–Al reference, R = 4.8 mm")
    pair = f"{scene.projectile.material} on {scene.target.material}"
    return Case(scene, False, f"{pair}; the paper's data are Al–Al, not shown")


def time_scale(scene) -> float:
    """Factor from the paper's times (R = 4.8 mm) to this scene's: R / 4.8 mm."""
    return scene.projectile.radius / reference.REFERENCE_RADIUS_MM


def with_speed(scene, speed: str, value: float | None = None):
    """The scene with another equivalent-speed choice (km/s for 'given')."""
    return scene.updated({"model": {"speed": speed, "speed_value": value}})


# --- figure plumbing --------------------------------------------------------------------------


def new_figure(nrows=1, ncols=1, **kwargs):
    """A matplotlib Figure on an Agg canvas and its axes (no pyplot, no global state)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    # No layout engine: each builder ends with lay_out(), which places the axes once.
    fig = Figure(figsize=kwargs.pop("figsize", FIGSIZE), dpi=DPI)
    FigureCanvasAgg(fig)
    return fig, fig.subplots(nrows, ncols, **kwargs)


def set_title(ax, text: str, **kwargs) -> None:
    """The axes' title at the top of its frame. Placed there, not searched for: matplotlib's
    automatic title position looks for tick labels it could overlap at every draw, which was
    a fifth of the plots' CPU; these axes have no tick labels on top, so the title lands at
    the same pixel either way."""
    ax.set_title(text, y=1.0, **kwargs)


def save(fig, path: Path) -> Path:
    """Write ``fig`` (made by :func:`new_figure`) as a PNG at :data:`DPI` dpi, in one draw.

    The figures have no layout engine (:func:`~gpm_fields.viz.plot_layout.lay_out` placed
    their axes), so this is their one draw; the Agg canvas's ``print_png`` makes the pixels
    ``Figure.savefig`` would. zlib at level 3 (Pillow's default is 6) takes a third less time
    to compress them, for files ~1 % smaller (these flat plots compress no better at 6)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = fig.canvas if isinstance(fig.canvas, FigureCanvasAgg) else FigureCanvasAgg(fig)
    fig.set_dpi(DPI)
    canvas.print_png(path, pil_kwargs={"compress_level": PNG_LEVEL})
    return path


def _sphere_outline(ax, radius):
    angle = np.linspace(0.0, 2.0 * np.pi, 361)
    ax.plot(radius * (np.cos(angle) - 1.0), radius * np.sin(angle), color="0.3", lw=1.0)


def _mirrored(x, r):
    """A front arc and its mirror image below the axis, as one curve through the apex."""
    return np.concatenate([x[::-1], x]), np.concatenate([-r[::-1], r])


# --- Fig 2: JIM -----------------------------------------------------------------------------------


def jim_velocities(scene, derived=None):
    """Fig 2: vAT, vAP (km/s) and UST against t (µs), with t0 marked."""
    d = derived or derive(scene)
    table = jim_table(d, n=400)
    t_max = min(d.tm, max(4.0 * d.t0, 0.3 * d.tm))
    fig, ax = new_figure()
    keep = table["t"] <= t_max
    ax.plot(table["t"][keep], table["v_at"][keep], label="vAT, collision point along the target")
    ax.plot(table["t"][keep], table["v_ap"][keep], label="vAP, collision point along the projectile")
    ax.axhline(d.us_target, color="k", lw=1.2, label=f"UST = {d.us_target:.3g} km/s, shock in the target")
    ax.axvline(d.t0, color="C3", ls="--", lw=1.2, label=f"model t0 = {d.t0:.3g} µs (vAT = UST)")
    ax.plot([d.t0], [d.us_target], "o", color="C3")
    if is_reference_case(scene):
        ax.axvline(reference.PAPER_T0, color="0.5", ls=":", lw=1.5, label="paper: t0 ≈ 0.12 µs")
    ax.set_xlim(0.0, t_max)
    ax.set_ylim(0.0, 4.0 * max(d.us_target, d.v0))
    ax.set_xlabel("time after impact t (µs)")
    ax.set_ylabel("speed (km/s)")
    set_title(ax, f"Jet initiation model (Fig 2): V0 = {d.v0:g} km/s, R = {d.radius:g} mm")
    ax.legend(loc="upper right", fontsize=9)
    ax.grid(alpha=0.3)
    lay_out(fig)
    return fig


# --- Fig 5: fronts at 0.5 µs for four velocities ---------------------------------------------


def _front_curve(scene, t, n=200):
    d = derive(scene)
    return _mirrored(*front.front_arc(d, t, n)), d


def fronts_by_velocity(scene):
    """Fig 5: the fronts at 0.5 µs (× R/4.8 mm) for V0 = 3, 4, 5, 6 km/s, in the sphere."""
    case = paper_case(scene)
    base = case.scene
    radius = base.projectile.radius
    t = PAPER_FRONT_TIME_US * time_scale(base)
    simulated = dict(zip(reference.table(1)["V0"], reference.table(1)["U_simulated"]))
    # One row of four: panels of the sphere's aspect sit side by side without the wide gaps
    # a 2 × 2 grid of equal-aspect panels leaves in a landscape figure.
    fig, axes = new_figure(1, 4, sharex=True, sharey=True, figsize=(13.0, 5.3))
    handles = {}
    for ax, v0 in zip(np.atleast_1d(axes).ravel(), PAPER_FIG5_VELOCITIES):
        at_v0 = base.updated({"impact": {"velocity": v0}})
        _sphere_outline(ax, radius)
        handles["plate face"] = ax.axvline(-v0 * t, color="0.6", ls=":", lw=1.2)
        choices = [("average", None, "U from Eq 20", "Eq 20"), ("hugoniot", None, "U = USP", "USP")]
        if case.paper_data and v0 in simulated:
            choices.append(("given", float(simulated[v0]), "U from SPH (Table 1)", "SPH"))
        values = []
        for speed, value, label, short in choices:
            (x, y), d = _front_curve(with_speed(at_v0, speed, value), t)
            (handles[label],) = ax.plot(x, y, _SPEED_STYLES[speed], lw=1.6)
            values.append(f"{short}: U = {d.u:.3g} km/s, k = {d.k:.2f}")
        # The numbers go in a band below the sphere, where no curve is (9 pt: readable).
        ax.text(0.03, 0.02, "\n".join(values), transform=ax.transAxes, va="bottom", fontsize=ANNOTATION_PT)
        set_title(ax, f"V0 = {v0:g} km/s", fontsize=10)
        ax.set_ylim(-radius * (1.05 + 0.17 * len(values)), radius * 1.05)
        ax.set_xlim(-2.0 * radius * 1.03, 0.06 * radius)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x (mm)")
    np.atleast_1d(axes).ravel()[0].set_ylabel("r (mm)")
    figure_legend(
        fig,
        list(handles.values()),
        [f"model front, {k}" if k != "plate face" else k for k in handles],
        "below",
        ncols=4,
        fontsize=ANNOTATION_PT,
    )
    fig.suptitle(f"Fronts at t = {t:.3g} µs (Fig 5), {case.note}", fontsize=11)
    lay_out(fig)
    return fig


# --- Fig 7: pressure along the front ------------------------------------------------------------


def front_pressure_profile(derived, t, n=200):
    """(r mm, P GPa) along the front at t (µs) by the scene's lateral law; empty without a front."""
    d = derived
    x, r = front.front_arc(d, t, n)
    if x.size == 0 or not front.has_front(d, t):
        return np.empty(0), np.empty(0)
    p = attenuation.front_pressure(
        d.lateral, r, t, radius=d.radius, v0=d.v0, u=d.u, p0=d.p0, delta_p=d.delta_p, t0=d.t0, release=d.release
    )
    return r, p


def pressure_along_front(scene, derived=None):
    """Fig 7: pressure on the front (GPa) against r (mm) at 0.1 … 0.8 µs (× R/4.8 mm)."""
    d = derived or derive(scene)
    fig, ax = new_figure()
    times = [t * time_scale(scene) for t in PAPER_FIG7_TIMES_US]
    colours = _colours(len(times))
    rim_rise = None
    for t, colour in zip(times, colours):
        r, p = front_pressure_profile(d, t)
        if r.size:
            ax.plot(r, p, color=colour, lw=1.8, label=f"{t:.3g} µs")
            # A rise at the outer end: the front there was made only just before (the collision
            # point reaches the equator at tm), so its path, and its attenuation, are short.
            if rim_rise is None and t > d.t0 and p[-1] - p.min() > 0.005 * d.p0 and np.argmin(p) > 0.8 * p.size:
                rim_rise = (float(r[-1]), float(p[-1]), t)
    ax.axvline(d.radius, color="0.5", ls=":", lw=1.0)
    # Left of the line: right of it the label ran past the axes (and the figure's edge).
    ax.text(
        d.radius,
        0.02,
        "r = R \n(surface) ",
        transform=ax.get_xaxis_transform(),
        fontsize=7,
        color="0.4",
        va="bottom",
        ha="right",
    )
    if rim_rise is not None:
        r_end, p_end, t_end = rim_rise
        ax.annotate(
            f"rise at the rim ({t_end:.2g} µs, near tm = {d.tm:.3g} µs):\nthe front there has only "
            "just formed,\nso its path, and its attenuation, are short\n(real in the model)",
            xy=(r_end, p_end),
            xytext=(0.5, 0.12),
            textcoords="axes fraction",
            fontsize=8,
            arrowprops={"arrowstyle": "->", "color": "0.3", "lw": 1.0},
        )
    ax.set_xlim(0.0, d.radius * 1.06)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("distance from the axis along the front r (mm)")
    ax.set_ylabel("pressure on the front (GPa)")
    set_title(
        ax,
        f"Pressure along the front (Fig 7), lateral law '{d.lateral}': V0 = {d.v0:g} km/s, t0 = {d.t0:.3g} µs",
        fontsize=11,
    )
    ax.legend(title="t", fontsize=8, ncols=4, loc="lower left")
    ax.grid(alpha=0.3)
    lay_out(fig)
    return fig


def _colours(n):
    from matplotlib import colormaps

    return colormaps["viridis"](np.linspace(0.0, 0.9, max(n, 1)))


# --- Fig 8: on the axis --------------------------------------------------------------------------


def _table2_row(v0):
    t2 = reference.table(2)
    match = np.flatnonzero(np.isclose(t2["V0"], v0))
    return None if match.size == 0 else {k: float(v[match[0]]) for k, v in t2.items()}


def axial_pressure(scene, derived=None):
    """Fig 8: P_ax (GPa) against x (mm) on the axis, and the front's position and pressure
    (x = −U·t) at 0.1 … 1.0 µs (× R/4.8 mm)."""
    d = derived or derive(scene)
    depth = np.linspace(0.0, 2.0 * d.radius, 200)
    fig, ax = new_figure()
    ax.plot(
        -depth,
        attenuation.axial_pressure(depth, d.radius, d.p0, d.delta_p),
        "k-",
        lw=1.5,
        label=f"P_ax = P0 − ΔP·d/2R\nP0 = {d.p0:.4g}, ΔP = {d.delta_p:.4g} GPa",
    )
    times = [t * time_scale(scene) for t in PAPER_FIG8_TIMES_US if d.u * t * time_scale(scene) <= 2 * d.radius]
    for t, colour in zip(times, _colours(len(times))):
        x = -d.u * t
        p = float(attenuation.axial_pressure(d.u * t, d.radius, d.p0, d.delta_p))
        ax.vlines(x, 0.0, p, color=colour, lw=1.2)
        ax.plot([x], [p], "o", color=colour, label=f"front at {t:.3g} µs")
    row = _table2_row(d.v0) if is_paper_pair(scene) else None
    if row is not None:
        ax.plot(
            [0.0, -2.0 * d.radius],
            [row["P0"], row["PL"]],
            "s",
            color="C3",
            ms=8,
            mfc="none",
            mew=2,
            label=f"paper Table 2: P0 = {row['P0']:g}, PL = {row['PL']:g} GPa",
        )
    ax.set_xlim(-2.0 * d.radius * 1.02, 0.02 * 2 * d.radius)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("x on the axis (mm); the front is at x = −U·t")
    ax.set_ylabel("peak pressure on the axis (GPa)")
    set_title(
        ax, f"Pressure on the axis (Fig 8)\nV0 = {d.v0:g} km/s, U = {d.u:.3g} km/s, R = {d.radius:g} mm", fontsize=11
    )
    # The axis spans the data (0 … P0); the legend (a dozen entries) sits beside the axes,
    # not in headroom bought by stretching the axis.
    ax.set_ylim(0.0, d.p0 * 1.06 if d.p0 > 0 else 1.0)
    figure_legend(fig, *ax.get_legend_handles_labels(), "beside", fontsize=8)
    ax.grid(alpha=0.3)
    lay_out(fig)
    return fig


# --- Fig 10: ΔP against P0 ------------------------------------------------------------------------


def attenuation_fit(scene):
    """Fig 10: ΔP (GPa) against P0 (GPa): Table 2, its least-squares fit and the scene's (a, b)."""
    case = paper_case(scene)
    d = derive(case.scene)
    fig, ax = new_figure()
    if case.paper_data:
        t2 = reference.table(2)
        fit = fit_attenuation(t2["P0"], t2["PL"])
        p0 = np.linspace(0.0, max(t2["P0"].max(), d.p0) * 1.08, 100)
        ax.plot(t2["P0"], t2["dP"], "o", color="C0", label="paper Table 2 (SPH)")
        ax.plot(
            p0,
            fit.a + fit.b * p0,
            "-",
            color="C0",
            label=f"least-squares fit: ΔP = {fit.a:.3g} + {fit.b:.3g}·P0 (R² = {fit.r_squared:.3f})",
        )
    else:
        p0 = np.linspace(0.0, d.p0 * 1.5, 100)
    ax.plot(p0, d.a + d.b * p0, "--", color="C3", label=f"scene: ΔP = {d.a:g} + {d.b:g}·P0")
    ax.plot(
        [d.p0],
        [d.delta_p],
        "*",
        color="C3",
        ms=12,
        label=f"V0 = {d.v0:g} km/s: P0 = {d.p0:.4g}, ΔP = {d.delta_p:.4g} GPa",
    )
    ax.set_xlim(left=0.0)
    ax.set_ylim(bottom=0.0)
    ax.set_xlabel("head pressure P0 (GPa)")
    ax.set_ylabel("axial pressure drop ΔP = P0 − PL (GPa)")
    set_title(ax, f"Axial attenuation (Fig 10, Eq 18)\n{case.note}", fontsize=11)
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    lay_out(fig)
    return fig


# --- Fig 11: front speed ---------------------------------------------------------------------------


def speed_choices(case: Case):
    """(label, scene) per equivalent-speed choice drawn in Fig 11."""
    s = case.scene
    out = [("hugoniot, U = USP", with_speed(s, "hugoniot")), ("average, Eq 20", with_speed(s, "average"))]
    if case.paper_data:
        out.append(
            (
                f"given {reference.PAPER_SIMULATED_U:g} km/s (SPH mean, Table 1)",
                with_speed(s, "given", reference.PAPER_SIMULATED_U),
            )
        )
    elif s.model.speed == "given":
        out.append((f"given {s.model.speed_value:g} km/s (scene)", s))
    return out


def front_speed(scene):
    """Fig 11 and Table 3: the front's on-axis depth (mm) and speed (km/s) against t (µs)."""
    case = paper_case(scene)
    # Without the paper's SPH speeds the speed panel would hold only flat lines (the GPM's
    # U is constant): the speeds then go in the legend and the figure has one panel.
    if case.paper_data:
        fig, (ax_depth, ax_speed) = new_figure(2, 1, sharex=True, figsize=(8.0, 6.5))
    else:
        fig, ax_depth = new_figure()
        ax_speed = None
    radius = case.scene.projectile.radius
    t_max = 0.0
    for (label, s), style in zip(speed_choices(case), ("-.", "-", "--")):
        d = derive(s)
        t = np.linspace(0.0, d.tl, 50)
        t_max = max(t_max, d.tl)
        ax_depth.plot(t, d.u * t, style, lw=1.6, label=f"{label}: U = {d.u:.3g} km/s")
        if ax_speed is not None:
            ax_speed.plot([0.0, d.tl], [d.u, d.u], style, lw=1.6, label=label)
    if case.paper_data:
        t3 = reference.table(3)
        t, depth = reference.sph_front_depth()
        ax_depth.plot(t, depth, "ks", mfc="none", label="paper Table 3 (SPH): depth = 2R − x_n")
        ax_speed.plot(t - 0.05, t3["U_n"], "ks", mfc="none", label="paper Table 3 (SPH): U_n per 0.1 µs")
        t_max = max(t_max, float(t.max()))
    ax_depth.axhline(2.0 * radius, color="0.5", lw=1, ls=":")
    ax_depth.text(0.0, 2.0 * radius, " rear pole, d = 2R", fontsize=7, color="0.4", va="bottom")
    ax_depth.set_ylabel("front depth on the axis d (mm)")
    ax_depth.set_ylim(0.0, 2.0 * radius * 1.12)
    ax_depth.legend(fontsize=8, loc="lower right")
    bottom = ax_depth if ax_speed is None else ax_speed
    bottom.set_xlabel("time after impact t (µs)")
    bottom.set_xlim(0.0, t_max * 1.02)
    if ax_speed is not None:
        ax_speed.set_ylabel("front speed (km/s)")
        ax_speed.legend(fontsize=8, loc="lower left")
    for ax in (ax_depth, ax_speed):
        if ax is not None:
            ax.grid(alpha=0.3)
    v0 = case.scene.impact.velocity
    fig.suptitle(f"Front position and speed (Fig 11, Table 3), V0 = {v0:g} km/s\n{case.note}", fontsize=11)
    lay_out(fig)
    return fig


# --- the effect ------------------------------------------------------------------------------------

#: file name -> figure builder(scene, derived)
PLOTS = {
    "jim_velocities.png": lambda scene, d: jim_velocities(scene, d),
    "fronts_by_velocity.png": lambda scene, d: fronts_by_velocity(scene),
    "pressure_along_front.png": lambda scene, d: pressure_along_front(scene, d),
    "axial_pressure.png": lambda scene, d: axial_pressure(scene, d),
    "attenuation_fit.png": lambda scene, d: attenuation_fit(scene),
    "front_speed.png": lambda scene, d: front_speed(scene),
}


def make_plots(scene, folder, derived=None, names=None) -> list[Path]:
    """Write the plots (all, or those in ``names``) for a scene into ``folder``; returns the paths."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    derived = derived or derive(scene)
    note = borrowed_attenuation(scene)
    paths = []
    for name, build in PLOTS.items():
        if names is None or name in names:
            fig = build(scene, derived)
            if note and name in PRESSURE_PLOTS:
                caption_borrowed(fig, note)
            paths.append(save(fig, folder / name))
    return paths


#: The plots whose curves depend on the attenuation constants (pressures, or U by Eq 20).
PRESSURE_PLOTS = ("pressure_along_front.png", "axial_pressure.png", "attenuation_fit.png", "front_speed.png")


def caption_borrowed(fig, note: str) -> None:
    """A caption beneath the figure: its pressures come from constants not fitted on the pair.
    Wrapped to the figure's width (a 9 pt character is ~0.07 in wide on average)."""
    import textwrap

    text = f"Warning: {note}; fit your own with `gpm-fields calibrate attenuation FILE.csv`"
    columns = int(fig.get_figwidth() / CAPTION_CHAR_IN)
    fig.supxlabel(textwrap.fill(text, columns), fontsize=9, color="#a02020")
    lay_out(fig)
