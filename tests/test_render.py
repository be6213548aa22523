"""The render effect: frames and movie of the default run, the front where the model puts it,
the [render] scene section, headless rendering, and runs that don't render import no pyvista."""

import json
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import gpm_fields
from gpm_fields.analysis.bench._child import render_default_frames
from gpm_fields.errors import SceneError
from gpm_fields.pipeline.run import run_scene
from gpm_fields.scene import schema_sections
from gpm_fields.viz import animation, render, surfaces
from gpm_fields.viz import labels as frame_labels

PLOT_NAMES = {
    "jim_velocities.png",
    "fronts_by_velocity.png",
    "pressure_along_front.png",
    "axial_pressure.png",
    "attenuation_fit.png",
    "front_speed.png",
}


# --- fast -------------------------------------------------------------------------------------


def test_render_options_defaults_are_the_schema_defaults():
    assert dict(gpm_fields.default_scene().render) == {k: v.default for k, v in schema_sections()["render"].items()}
    assert render.RenderOptions.from_scene(gpm_fields.default_scene()) == render.RenderOptions()


def test_schema_colormaps_exist_in_matplotlib():
    from matplotlib import colormaps

    allowed = schema_sections()["render"]["colormap"].check
    names = [n for n in colormaps if _allowed(allowed, n)]
    assert len(names) == 24 and "viridis_r" in names


def _allowed(check, name):
    try:
        check("render.colormap", name)
        return True
    except SceneError:
        return False


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("colormap", "viridiss", "did you mean 'viridis'"),
        ("camera", "front", "allowed: 'iso', 'side', 'top'"),
        ("width", 10, "[64, 7680]"),
        ("fps", 0, "[1, 120]"),
        ("show_front", "yes", "true or false"),
        ("movie", "avi", "'mp4', 'gif', 'none'"),
    ],
)
def test_bad_render_values_are_scene_errors(key, value, message):
    with pytest.raises(SceneError, match=None) as info:
        gpm_fields.default_scene().updated({"render": {key: value}})
    assert f"render.{key}" in str(info.value) and message in str(info.value)


@pytest.mark.parametrize("p0", [0.003, 0.7, 1.2, 17.3, 29.7, 43.18, 88.54, 150.0, 2.5e4])
def test_colour_range_covers_p0_with_round_labels(p0):
    (lo, hi), n_labels, fmt = frame_labels.colour_range(p0)
    assert lo == 0.0 and p0 <= hi <= 1.6 * p0
    step = hi / (n_labels - 1)
    labels = [fmt % (i * step) for i in range(n_labels)]
    assert len(set(labels)) == n_labels  # distinct, i.e. enough decimals
    assert 3 <= n_labels <= 11


def test_axisymmetric_section_mirrors_and_keeps_orientation():
    xr = np.array([[0.0, 0.0], [-1.0, 0.0], [-0.5, 0.5]])
    cells = np.array([[0, 1, 2]])
    pts, faces, source = surfaces.axisymmetric_section(xr, cells)
    assert pts.shape == (6, 3) and (pts[:, 2] == 0).all()
    np.testing.assert_array_equal(source, [0, 1, 2, 0, 1, 2])
    np.testing.assert_allclose(pts[3:, 1], -pts[:3, 1])

    def area(tri):
        a, b, c = pts[tri, :2]
        return (b - a)[0] * (c - a)[1] - (b - a)[1] * (c - a)[0]

    assert np.sign(area(faces[0])) == np.sign(area(faces[1]))


def test_headless_backend_is_chosen_without_a_display():
    code = textwrap.dedent("""
        import os
        for k in ("DISPLAY", "WAYLAND_DISPLAY", "VTK_DEFAULT_OPENGL_WINDOW"):
            os.environ.pop(k, None)
        from gpm_fields.viz import render
        print(render.select_headless_backend())
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() in ("vtkEGLRenderWindow", "vtkOSOpenGLRenderWindow")


def test_run_without_render_or_plots_imports_neither(tmp_path):
    code = textwrap.dedent(f"""
        import sys, gpm_fields
        from gpm_fields.pipeline.run import run_scene
        scene = gpm_fields.default_scene().updated({{"effects": ["arrival_time"]}})
        run_scene(scene, {str(tmp_path / "out")!r})
        print(sorted({{m.split(".")[0] for m in sys.modules}} & {{"pyvista", "matplotlib", "imageio", "PIL"}}))
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# The command run as `python -m gpm_fields.cli` runs it; what it imported printed as it exits
# (it leaves by os._exit once its exit handlers ran).
_COMMAND_MODULES = """
import atexit, runpy, sys
atexit.register(lambda: print(sorted(m for m in sys.modules if m.split(".")[0] == "pyvista")[:5], flush=True))
sys.argv = ["gpm-fields", *sys.argv[1:]]
runpy.run_module("gpm_fields.cli", run_name="__main__", alter_sys=True)
"""


@pytest.mark.slow
def test_a_default_run_renders_its_frames_without_pyvista(tmp_path):
    # pyvista's plotting layer cost the run's parent ~0.3 s of CPU more than the VTK modules
    # the frames need (docs/speed.md): the frames are drawn with VTK itself.
    cmd = [sys.executable, "-c", _COMMAND_MODULES, "run", "-q", "-o", str(tmp_path / "out")]
    out = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.splitlines()[-1] == "[]"
    assert len(list((tmp_path / "out" / "frames").glob("frame_*.png"))) == 21


def test_a_frame_is_drawn_without_pyvista():
    # What a frame worker does, in a fresh process: set up a renderer, draw one frame.
    code = textwrap.dedent("""
        import sys
        import gpm_fields
        from gpm_fields.pipeline.context import Context
        from gpm_fields.pipeline.registry import run_effects
        from gpm_fields.viz import render
        scene = gpm_fields.default_scene()
        ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
        run_effects(ctx, ["peak_pressure", "times"])
        r = render.FrameRenderer(ctx.derived, ctx.mesh, ctx.static["arrival_time"], ctx.static["peak_pressure"],
                                 scene.target.thickness, ctx.times, render.RenderOptions(width=320, height=180))
        image = r.render(float(ctx.times[10]))
        r.close()
        print(image.shape, image.dtype, sorted(m for m in sys.modules if m.split(".")[0] == "pyvista")[:5])
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "(180, 320, 3) uint8 []"


# --- the front in a rendered frame ----------------------------------------------------------------


@pytest.fixture(scope="module")
def field_context():
    from gpm_fields.pipeline.context import Context
    from gpm_fields.pipeline.registry import run_effects

    scene = gpm_fields.default_scene()
    ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
    run_effects(ctx, ["peak_pressure", "times"])
    return ctx


def _renderer(ctx, **options):
    return render.FrameRenderer(
        ctx.derived,
        ctx.mesh,
        ctx.static["arrival_time"],
        ctx.static["peak_pressure"],
        ctx.scene.target.thickness,
        ctx.times,
        render.RenderOptions(width=480, height=270, **options),
    )


def _patch(image, pixel, half=1):
    col, row = (int(round(v)) for v in pixel)
    return image[row - half : row + half + 1, col - half : col + half + 1].reshape(-1, 3).astype(int)


def _is_front(rgb):
    return (rgb >= 225).all(axis=-1)  # the front is drawn white; no colour map entry is white


def _is_unshocked(rgb):
    return (np.ptp(rgb, axis=-1) < 12) & (rgb.min(axis=-1) > 60) & (rgb.max(axis=-1) < 225)


@pytest.mark.slow
@pytest.mark.parametrize("camera", ["side", "iso"])
@pytest.mark.parametrize("t", [0.25, 0.5, 0.8])
def test_front_apex_is_drawn_at_minus_u_t_on_the_axis(field_context, camera, t):
    ctx = field_context
    d = ctx.derived
    renderer = _renderer(ctx, camera=camera)
    try:
        image = renderer.render(t)
        apex = renderer.world_to_pixel([[-d.u * t, 0.0, 0.0]])[0]
        assert _is_front(_patch(image, apex)).any()
        # 0.6 mm ahead of the front on the axis: not reached, neutral; 0.6 mm behind: coloured.
        ahead = renderer.world_to_pixel([[-d.u * t - 0.6, 0.0, 0.0]])[0]
        behind = renderer.world_to_pixel([[-d.u * t + 0.6, 0.0, 0.0]])[0]
        assert _is_unshocked(_patch(image, ahead, 0)).all()
        rgb = _patch(image, behind, 0)
        assert not _is_unshocked(rgb).any() and not _is_front(rgb).any()
    finally:
        renderer.close()


@pytest.mark.slow
def test_plate_is_drawn_beside_the_sphere_at_its_face_and_moves(field_context):
    ctx = field_context
    d, h = ctx.derived, ctx.scene.target.thickness
    renderer = _renderer(ctx, camera="side", show_front=False)
    try:
        seen = []
        for t in (0.1, 0.5):
            image = renderer.render(t)
            inside = renderer.world_to_pixel([[-d.v0 * t + h / 2, 1.15 * d.radius, 0.0]])[0]
            before = renderer.world_to_pixel([[-d.v0 * t - 0.4, 1.15 * d.radius, 0.0]])[0]
            plate = _patch(image, inside, 0)[0]
            background = _patch(image, before, 0)[0]
            assert plate[2] > plate[0] and plate.sum() > background.sum() + 50
            seen.append(inside[0])
        assert seen[1] < seen[0]  # moved in −x, which is to the left in the side view
    finally:
        renderer.close()


# --- the default run ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def default_run(tmp_path_factory):
    return run_scene(gpm_fields.default_scene(), tmp_path_factory.mktemp("render") / "out")


def _read_movie(folder):
    import imageio.v3 as iio

    movie = folder / "front.mp4"
    if not movie.exists():
        movie = folder / "front.gif"
    return movie, iio.imread(movie, index=None)


@pytest.mark.slow
def test_default_run_writes_frames_movie_and_plots(default_run):
    folder = default_run.folder
    frames = sorted((folder / "frames").glob("frame_*.png"))
    assert len(frames) >= 10
    assert [f.name for f in frames] == [animation.frame_name(i) for i in range(len(frames))]
    movie, video = _read_movie(folder)
    assert video.shape[0] == len(frames) and video.shape[1:3] == (720, 1280)
    assert {p.name for p in (folder / "plots").glob("*.png")} == PLOT_NAMES
    listed = json.loads((folder / "summary.json").read_text(encoding="utf-8"))["files"]
    assert movie.name in listed and "frames/frame_0000.png" in listed and "plots/front_speed.png" in listed


@pytest.mark.slow
def test_frames_are_not_blank_and_change_over_time(default_run):
    import imageio.v3 as iio

    frames = sorted((default_run.folder / "frames").glob("frame_*.png"))
    images = [iio.imread(f).astype(float) for f in frames]
    assert all(im.shape == (720, 1280, 3) for im in images)
    assert all(im.std() > 20 for im in images)
    changes = [np.abs(b - a).mean() for a, b in zip(images, images[1:])]
    assert min(changes) > 0.05
    assert np.abs(images[-1] - images[0]).mean() > 5
    # The time label (top right, at the head of the panel) differs between consecutive frames.
    labels = [im[:70, -320:] for im in images]
    assert all(np.abs(b - a).sum() > 0 for a, b in zip(labels, labels[1:]))


@pytest.mark.slow
def test_gif_fallback_has_the_same_frames(tmp_path, field_context):
    ctx = field_context
    options = render.RenderOptions(width=160, height=90, movie="gif")
    paths = render_default_frames(ctx, ctx.times[:4], tmp_path, options)
    assert paths[-1].name == "front.gif"
    _, video = _read_movie(tmp_path)
    assert video.shape[0] == 4


@pytest.mark.slow
def test_odd_frame_size_still_makes_an_mp4(tmp_path, field_context):
    if not animation.ffmpeg_available():
        pytest.skip("no ffmpeg")
    ctx = field_context
    options = render.RenderOptions(width=161, height=91)
    render_default_frames(ctx, ctx.times[:3], tmp_path, options)
    _, video = _read_movie(tmp_path)
    assert video.shape[0] == 3


@pytest.mark.slow
def test_3d_mesh_renders(tmp_path):
    scene = gpm_fields.default_scene().updated(
        {
            "effects": ["render"],
            "mesh": {"kind": "3d", "size": 1.2},
            "output": {"times": 3},
            "render": {"width": 320, "height": 180, "camera": "side"},
        }
    )
    result = run_scene(scene, tmp_path / "out")
    import imageio.v3 as iio

    image = iio.imread(result.folder / "frames" / "frame_0002.png")
    assert image.shape == (180, 320, 3) and image.std() > 20


@pytest.mark.slow
def test_mp4_is_encoded_with_the_cheap_settings_and_keeps_the_frames(tmp_path, field_context):
    # x264 writes its settings into the stream: the cheap 'ultrafast' preset (no CABAC, diamond
    # motion search, no sub-pixel refinement) at rate factor 17, which costs ~40 % less CPU
    # than 'veryfast' at 15 for the same look (docs/speed.md).
    if not animation.ffmpeg_available():
        pytest.skip("no ffmpeg")
    ctx = field_context
    render_default_frames(ctx, ctx.times[::5], tmp_path, render.RenderOptions(width=320, height=180))
    stream = (tmp_path / "front.mp4").read_bytes()
    settings = stream[stream.index(b"options: ") :].split(b"\x00")[0].decode().split()
    for setting in ("cabac=0", "me=dia", "subme=0", "crf=17.0"):
        assert setting in settings
    _, video = _read_movie(tmp_path)
    frames = sorted((tmp_path / "frames").glob("frame_*.png"))
    assert video.shape[0] == len(frames)
    for decoded, png in zip(video, frames):
        from gpm_fields.viz.images import read_png

        error = np.abs(decoded[..., :3].astype(float) - read_png(png)).mean()
        # Of 255, mostly yuv420p's halved colour resolution at this small size: 2.23-2.39 here,
        # 2.25-2.42 with the former 'veryfast' at 15.
        assert error < 2.5, (png.name, error)


_PRELOAD = """
import sys
from gpm_fields import signals
if sys.argv[1] == "command":
    signals.install()
from gpm_fields.viz import render
from gpm_fields.pipeline.effects import plots
assert "matplotlib" not in sys.modules
render.preload()  # matplotlib's colour maps (no artists), as a run's render effect prepares
plots.preload()  # then its figures, as the plots effect prepares
import matplotlib.artist
from matplotlib.lines import Line2D
print("skipped" if "not listed here" in Line2D.set.__doc__ else "listed", "markeredgecolor" in Line2D.set.__doc__)
print(matplotlib.artist.kwdoc.__module__, "Properties:" in matplotlib.artist.kwdoc(Line2D))
"""


@pytest.mark.parametrize("process, docs", [("command", "skipped False"), ("library", "listed True")])
def test_the_command_imports_matplotlib_without_its_property_lists(process, docs):
    # The lists matplotlib builds into its artists' docstrings at import cost 0.2-0.3 s of CPU
    # (docs/speed.md); the command line skips them, a library caller keeps them, and
    # matplotlib's kwdoc is its own again once the imports are done.
    done = subprocess.run([sys.executable, "-c", _PRELOAD, process], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stderr
    assert done.stdout.splitlines() == [docs, "matplotlib.artist True"]
