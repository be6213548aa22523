"""The plots effect: the paper's figures from the model, which case each is drawn for, and
the qualitative shapes the paper reports."""

import numpy as np
import pytest

import gpm_fields
from gpm_fields.physics import reference
from gpm_fields.scene import builtin_scene
from gpm_fields.viz import plots

NAMES = set(plots.PLOTS)


def _texts(fig):
    out = [t.get_text() for t in fig.texts]
    if fig._suptitle is not None:
        out.append(fig._suptitle.get_text())
    for ax in fig.axes:
        out.append(ax.get_title())
        out.extend([ax.get_xlabel(), ax.get_ylabel()])
        legend = ax.get_legend()
        if legend is not None:
            out.extend(t.get_text() for t in legend.get_texts())
    for legend in fig.legends:
        out.extend(t.get_text() for t in legend.get_texts())
    return " | ".join(out)


@pytest.fixture(scope="module")
def default_plots(tmp_path_factory):
    folder = tmp_path_factory.mktemp("plots")
    return plots.make_plots(gpm_fields.default_scene(), folder)


def test_six_pngs_of_modest_size(default_plots):
    from PIL import Image

    assert (
        {p.name for p in default_plots}
        == NAMES
        == {
            "jim_velocities.png",
            "fronts_by_velocity.png",
            "pressure_along_front.png",
            "axial_pressure.png",
            "attenuation_fit.png",
            "front_speed.png",
        }
    )
    for path in default_plots:
        with Image.open(path) as image:
            assert image.format == "PNG" and image.size[0] >= 700
            assert np.asarray(image.convert("L")).std() > 10
        assert path.stat().st_size < 150_000


def test_axis_labels_carry_units():
    scene = gpm_fields.default_scene()
    d = gpm_fields.derive(scene)
    for name, build in plots.PLOTS.items():
        fig = build(scene, d)
        for ax in fig.axes:
            for label in (ax.get_xlabel(), ax.get_ylabel()):
                if label:
                    assert any(u in label for u in ("(mm)", "(µs)", "(km/s)", "(GPa)")), (name, label)


def test_reference_figures_show_the_papers_data():
    scene = gpm_fields.default_scene()
    assert "paper: t0 ≈ 0.12 µs" in _texts(plots.jim_velocities(scene))
    assert "SPH (Table 1)" in _texts(plots.fronts_by_velocity(scene))
    assert "paper Table 2" in _texts(plots.attenuation_fit(scene))
    assert "paper Table 2: P0 = 88.56" in _texts(plots.axial_pressure(scene))
    text = _texts(plots.front_speed(scene))
    assert "paper Table 3" in text and "given 8.49 km/s" in text and "hugoniot" in text and "average" in text


def test_other_materials_draw_their_own_model_and_say_the_paper_is_al_al():
    scene = builtin_scene("steel-on-al")
    for build in (plots.fronts_by_velocity, plots.attenuation_fit, plots.front_speed):
        text = _texts(build(scene))
        assert "the paper's data are Al–Al, not shown" in text
        assert "paper Table" not in text and "SPH" not in text
    assert "paper" not in _texts(plots.jim_velocities(scene))


def test_al_al_scene_at_another_velocity_uses_the_reference_for_figs_5_10_11():
    scene = gpm_fields.default_scene().updated({"impact": {"velocity": 4.0}})
    case = plots.paper_case(scene)
    assert case.paper_data
    assert case.scene.impact.velocity == reference.REFERENCE_VELOCITY_KMS
    assert case.scene.projectile.radius == reference.REFERENCE_RADIUS_MM
    assert case.scene.model.attenuation == scene.model.attenuation
    assert not plots.is_reference_case(scene) and plots.is_reference_case(gpm_fields.default_scene())


def test_speed_choices_for_fig_11():
    case = plots.paper_case(gpm_fields.default_scene())
    us = [gpm_fields.derive(s).u for _, s in plots.speed_choices(case)]
    # The paper: USP 9.86 (Table 1), Eq 20's U 8.83, the simulated 8.49 km/s.
    assert us == pytest.approx([reference.PAPER_U0, reference.PAPER_U, reference.PAPER_SIMULATED_U], abs=1e-2)


def test_fig7_staged_law_is_concave_then_flat_then_convex():
    d = gpm_fields.derive(gpm_fields.default_scene())

    def edge_over_axis(t):
        r, p = plots.front_pressure_profile(d, t)
        assert r[0] == 0.0
        return p[-1] / p[0]

    assert edge_over_axis(0.1) > 1.02
    assert edge_over_axis(0.2) == pytest.approx(1.0, abs=0.05)
    for t in (0.3, 0.5, 0.8):
        assert edge_over_axis(t) < 0.98


def test_time_scale_follows_the_radius():
    big = gpm_fields.default_scene().updated({"projectile": {"radius": 9.6}})
    assert plots.time_scale(big) == pytest.approx(2.0)


def test_plots_effect_needs_no_pyvista(tmp_path):
    import subprocess
    import sys

    code = (
        "import sys, gpm_fields\nfrom gpm_fields.pipeline.run import run_scene\n"
        "run_scene(gpm_fields.default_scene().updated({'effects': ['plots']}), sys.argv[1])\n"
        "print('pyvista' in sys.modules, 'vtkmodules' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code, str(tmp_path / "o")], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "False"]
    assert {p.name for p in (tmp_path / "o" / "plots").glob("*.png")} == NAMES


def test_fig11_without_the_papers_data_is_one_panel_and_with_them_two():
    from gpm_fields.scene import builtin_scene

    assert len(plots.front_speed(builtin_scene("steel-on-al")).axes) == 1
    assert len(plots.front_speed(gpm_fields.default_scene()).axes) == 2


def test_fig7_explains_the_rise_at_the_rim_and_shows_the_surface():
    fig = plots.pressure_along_front(gpm_fields.default_scene())
    ax = fig.axes[0]
    texts = " ".join(t.get_text() for t in ax.texts)
    assert "rise at the rim (0.7 µs" in texts and "r = R" in texts
    assert ax.get_xlim()[1] > gpm_fields.default_scene().projectile.radius  # not clipped at r = R


def test_fig8_legend_sits_above_the_data():
    fig = plots.axial_pressure(gpm_fields.default_scene())
    ax = fig.axes[0]
    fig.canvas.draw()
    legend = (ax.get_legend() or fig.legends[0]).get_window_extent()
    # Every drawn point of the law and of the fronts lies outside the legend's box.
    for line in ax.get_lines():
        xy = ax.transData.transform(line.get_xydata())
        assert not legend.count_contains(xy), line.get_label()


def test_a_plot_is_drawn_once_and_looks_as_savefig_draws_it(tmp_path, monkeypatch):
    # A figure is drawn once (bench default_run_cpu_over_frames): no layout engine drawing it
    # to measure it first; save() makes the pixels savefig makes.
    from matplotlib.figure import Figure
    from PIL import Image

    scene = gpm_fields.default_scene()
    draws = []
    real_draw = Figure.draw
    monkeypatch.setattr(Figure, "draw", lambda fig, renderer: (draws.append(fig), real_draw(fig, renderer))[1])
    for name in ("fronts_by_velocity.png", "axial_pressure.png"):
        draws.clear()
        ours = plots.save(plots.PLOTS[name](scene, None), tmp_path / name)
        assert len(draws) == 1, name
        reference_fig = plots.PLOTS[name](scene, None)
        reference_fig.savefig(tmp_path / f"savefig_{name}", dpi=plots.DPI)
        with Image.open(ours) as a, Image.open(tmp_path / f"savefig_{name}") as b:
            assert a.mode == b.mode == "RGBA" and a.info["Software"] == b.info["Software"]
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))
        # Compressed at zlib level 3 (the zlib header's FLEVEL 1, "fast"), not Pillow's 6 (2).
        idat = ours.read_bytes().index(b"IDAT") + 4
        assert ours.read_bytes()[idat + 1] >> 6 == 1
