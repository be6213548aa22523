"""Frames rendered on several cores are those of a serial render, bit for bit; the movie is
assembled from the PNGs frame by frame (MP4 and the streaming GIF writer)."""

import subprocess
import sys
import textwrap

import numpy as np
import pytest

import gpm_fields
from gpm_fields.viz import animation, images, render


@pytest.fixture(scope="module")
def field_context():
    from gpm_fields.pipeline.context import Context
    from gpm_fields.pipeline.registry import run_effects

    scene = gpm_fields.default_scene()
    ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
    run_effects(ctx, ["peak_pressure", "times"])
    return ctx


def _render(ctx, folder, workers, times, **options):
    timings = {}
    paths = animation.render_frames(
        ctx.derived,
        ctx.mesh,
        ctx.static["arrival_time"],
        ctx.static["peak_pressure"],
        2.2,
        times,
        folder,
        render.RenderOptions(width=240, height=136, **options),
        timings=timings,
        workers=workers,
        caption="caption",
    )
    return paths, timings


def test_default_workers_is_the_usable_cores():
    assert 1 <= animation.default_workers() <= (__import__("os").cpu_count() or 1)


def test_workers_key_is_validated():
    from gpm_fields.errors import SceneError

    assert render.RenderOptions.from_scene(gpm_fields.default_scene()).workers is None
    scene = gpm_fields.default_scene().updated({"render": {"workers": 3}})
    assert render.RenderOptions.from_scene(scene).workers == 3
    with pytest.raises(SceneError, match="render.workers"):
        gpm_fields.default_scene().updated({"render": {"workers": 0}})


_SERIAL_AND_PARALLEL = """
import subprocess
import sys
from pathlib import Path
import numpy as np
import gpm_fields
from gpm_fields.pipeline.context import Context
from gpm_fields.pipeline.registry import run_effects
from gpm_fields.viz import animation, images, render

scene = gpm_fields.default_scene()
ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
run_effects(ctx, ["peak_pressure", "times"])
out = Path(sys.argv[1])
for label, workers in (("forked", 2), ("serial", 1), ("spawned", 2)):
    if label == "spawned":  # a renderer left open here: its driver stays loaded
        kept = render.FrameRenderer(ctx.derived, ctx.mesh, ctx.static["arrival_time"], ctx.static["peak_pressure"],
                                    2.2, ctx.times, render.RenderOptions(width=64, height=64))
        kept.render(0.1)
    timings = {}
    movie = "gif" if label != "serial" else "none"
    animation.render_frames(ctx.derived, ctx.mesh, ctx.static["arrival_time"], ctx.static["peak_pressure"], 2.2,
                            ctx.times[::4], out / label, render.RenderOptions(width=240, height=136, movie=movie),
                            timings=timings, workers=workers, caption="caption")
    print(label, timings["start_method"], timings["workers"], len(timings["frame_seconds"]))
"""


@pytest.mark.slow
def test_parallel_frames_are_the_serial_frames_bit_for_bit(tmp_path):
    # In a fresh process: the first parallel render forks its workers (no OpenGL driver
    # loaded yet); with a renderer open here (its driver loaded), the last one spawns them.
    import subprocess

    done = subprocess.run(
        [sys.executable, "-c", _SERIAL_AND_PARALLEL, str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    n = len(range(0, 21, 4))
    assert done.stdout.split("\n")[:3] == [f"forked fork 2 {n}", f"serial none 1 {n}", f"spawned spawn 2 {n}"]
    names = [animation.frame_name(i) for i in range(n)]
    for label in ("forked", "serial", "spawned"):
        assert sorted(p.name for p in (tmp_path / label / "frames").iterdir()) == names
    for name in names:
        serial = images.read_png(tmp_path / "serial" / "frames" / name)
        for label in ("forked", "spawned"):
            np.testing.assert_array_equal(images.read_png(tmp_path / label / "frames" / name), serial)
    import imageio.v3 as iio

    # The movies hold the frames in order: forked workers send theirs, spawned ones are read back.
    for label in ("forked", "spawned"):
        video = iio.imread(tmp_path / label / "front.gif", index=None)
        assert video.shape[0] == n
        for frame, name in zip(video, names):
            png = images.read_png(tmp_path / "serial" / "frames" / name)
            assert np.abs(frame[..., :3].astype(int) - png).mean() < 4


class _Sink:
    def __init__(self):
        self.frames = []

    def append(self, image):
        self.frames.append(int(image[0, 0, 0]))


def test_frames_reach_the_movie_in_order_holding_at_most_the_budget(tmp_path):
    frame = lambda i: np.full((4, 4, 3), i, np.uint8)  # noqa: E731
    sink = _Sink()
    feeder = animation._InOrder(sink, tmp_path, 6, keep_bytes=2 * 48)  # room for two frames
    for i in (3, 1, 4, 5):  # ahead of their turn: 3 and 1 are kept, 4 and 5 only noted
        images.write_png(tmp_path / animation.frame_name(i), frame(i))
        feeder.offer(i, frame(i))
        assert feeder._kept <= feeder.keep_bytes and sink.frames == []
    assert [i for i, image in feeder._waiting.items() if image is not None] == [3, 1]
    images.write_png(tmp_path / animation.frame_name(2), frame(2))
    feeder.poll_files()  # frame 0 is not written yet: nothing can go
    assert sink.frames == []
    feeder.offer(0, frame(0))
    assert sink.frames == [0, 1]  # 2 was written but never offered: its PNG is read on the next poll
    feeder.poll_files()
    assert sink.frames == [0, 1, 2, 3, 4, 5] and feeder._kept == 0
    feeder.offer(2, frame(2))  # a frame offered twice goes once
    assert sink.frames == [0, 1, 2, 3, 4, 5]


@pytest.mark.slow
def test_helpers_do_not_rerun_an_unguarded_main_script(tmp_path):
    # A user's script without `if __name__ == "__main__":` must run once, not once per helper.
    script = tmp_path / "user.py"
    script.write_text(
        textwrap.dedent(f"""
        import gpm_fields
        from gpm_fields.pipeline.run import run_scene
        print("RUN")
        scene = gpm_fields.default_scene().updated({{"effects": ["render"], "output": {{"times": 3}},
            "render": {{"width": 96, "height": 64, "workers": 2, "movie": "none"}}}})
        run_scene(scene, {str(tmp_path / "out")!r})
    """)
    )
    import subprocess

    done = subprocess.run([sys.executable, str(script)], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert done.stdout.count("RUN") == 1
    assert len(list((tmp_path / "out" / "frames").glob("frame_*.png"))) == 3


@pytest.mark.slow
def test_movie_is_assembled_from_the_frames_in_order(tmp_path, field_context):
    import imageio.v3 as iio

    times = field_context.times[::5]
    paths, _ = _render(field_context, tmp_path, 2, times, movie="gif")
    assert paths[-1].name == "front.gif"
    video = iio.imread(paths[-1], index=None)
    assert video.shape[0] == len(times)
    for frame, png in zip(video, paths[:-1]):
        assert np.abs(frame[..., :3].astype(int) - images.read_png(png)).mean() < 4


@pytest.mark.slow
def test_peak_python_memory_does_not_grow_with_the_frames(tmp_path, field_context):
    import tracemalloc

    def peak(n):
        times = np.linspace(0.0, field_context.derived.t_end, n)
        tracemalloc.start()
        try:
            animation.render_frames(
                field_context.derived,
                field_context.mesh,
                field_context.static["arrival_time"],
                field_context.static["peak_pressure"],
                2.2,
                times,
                tmp_path / str(n),
                render.RenderOptions(width=160, height=96, movie="gif"),
                workers=1,
            )
            return tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()

    peak(3)  # warm: imports, OpenGL
    small, large = peak(10), peak(70)
    frame_bytes = 160 * 96 * 3
    # Frames kept in memory would add 60 × 46 kB = 2.8 MB; streamed, the peak stays put.
    assert large - small < 10 * frame_bytes, (small, large)


@pytest.mark.slow
def test_a_daemonic_process_renders_its_frames_itself(tmp_path):
    # A multiprocessing.Pool worker may not start children: the frames are rendered there.
    import multiprocessing

    with multiprocessing.get_context("spawn").Pool(1) as pool:
        method, workers, names = pool.apply(_render_in_a_pool_worker, (str(tmp_path),))
    assert (method, workers) == ("none", 1)
    assert names == [animation.frame_name(i) for i in range(3)]


def _render_in_a_pool_worker(folder):
    from pathlib import Path

    from gpm_fields.pipeline.context import Context
    from gpm_fields.pipeline.registry import run_effects

    scene = gpm_fields.default_scene()
    ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
    run_effects(ctx, ["peak_pressure", "times"])
    _, timings = _render(ctx, Path(folder), 2, ctx.times[:3], movie="none")
    names = sorted(p.name for p in (Path(folder) / "frames").iterdir())
    return timings["start_method"], timings["workers"], names


_RENDERERS_BUILT = """
import os, sys
import gpm_fields
from gpm_fields.pipeline.context import Context
from gpm_fields.pipeline.registry import run_effects
from gpm_fields.viz import animation, render

built = []
real_init = render.FrameRenderer.__init__
def counted(self, *args, **kwargs):
    built.append(os.getpid())
    with open(sys.argv[2], "a") as log:
        log.write(f"{os.getpid()}\\n")
    real_init(self, *args, **kwargs)
render.FrameRenderer.__init__ = counted
scene = gpm_fields.default_scene()
ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
run_effects(ctx, ["peak_pressure", "times"])
timings = {}
animation.render_frames(ctx.derived, ctx.mesh, ctx.static["arrival_time"], ctx.static["peak_pressure"], 2.2,
                        ctx.times[::4], sys.argv[1], render.RenderOptions(width=160, height=90, movie="none"),
                        timings=timings, workers=2)
print(timings["start_method"], os.getpid())
"""


@pytest.mark.slow
def test_forked_workers_share_one_renderer_built_before_the_fork(tmp_path):
    # Its set-up (surfaces, actors, camera) is done once in the parent, which renders nothing
    # with it; each worker's first frame opens that worker's own OpenGL context.
    import subprocess

    log = tmp_path / "built.txt"
    done = subprocess.run(
        [sys.executable, "-c", _RENDERERS_BUILT, str(tmp_path / "out"), str(log)],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    method, parent = done.stdout.split()
    assert method == "fork"
    assert log.read_text().split() == [parent]
    assert len(list((tmp_path / "out" / "frames").glob("frame_*.png"))) == len(range(0, 21, 4))


@pytest.mark.skipif(not animation.ffmpeg_available(), reason="no ffmpeg")
def test_the_mp4_is_written_without_importing_imageio(tmp_path):
    # imageio-ffmpeg's writer directly: imageio's registry and Pillow's plugins cost ~30 ms a run.
    script = textwrap.dedent(
        f"""
        import sys
        import numpy as np
        from gpm_fields.viz import animation, render
        frames = [np.full((36, 64, 3), 40 * i, np.uint8) for i in range(4)]
        path = animation.write_movie({str(tmp_path)!r}, frames, render.RenderOptions(movie="mp4", fps=5))
        print(path.name, "imageio" in sys.modules)
        """
    )
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=120, check=True)
    assert done.stdout.split() == ["front.mp4", "False"]
    import imageio.v3 as iio

    video = iio.imread(tmp_path / "front.mp4", index=None)
    assert video.shape == (4, 36, 64, 3)
    assert np.abs(video[:, 18, 32, 0].astype(int) - [0, 40, 80, 120]).max() <= 3
