"""The render figures: seconds per frame, the speed-up on every core over one, the memory of
500 frames over 20. The speed-up and the memory are measured in fresh processes, the
modules of :mod:`._child` run with ``python -m``.

Units: seconds, MB (2²⁰ bytes); ratios are dimensionless.
"""

from __future__ import annotations

import json
import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

#: The child modules, run with ``python -m`` in a fresh process.
RENDER_RUN = "gpm_fields.analysis.bench._child.render_run"
PEAK_RSS = "gpm_fields.analysis.bench._child.peak_rss"


def measure_seconds_per_frame(
    scene=None, width: int = 1280, height: int = 720, frames: int | None = None, camera: str = "iso"
) -> dict[str, Any]:
    """Render the scene's output times (or the first ``frames`` of them) and time each frame.

    A frame is what the render effect does per output time: clip the cut-open projectile
    at the front, rebuild the front, render off-screen, write the PNG. Returns frames,
    width, height (px), camera, setup_s (surfaces and VTK scene, s), first_frame_s (OpenGL
    context and shaders included, s), median_frame_s (over the frames after the first, s),
    movie_s (encoding, s), backend (VTK's window class) and cores.
    """
    from ...model import derive
    from ...pipeline.context import Context
    from ...pipeline.registry import run_effects
    from ...scene import default_scene
    from ...viz import animation, images, render

    scene = scene or default_scene()
    ctx = Context(scene=scene, derived=derive(scene), folder=None)
    run_effects(ctx, ["peak_pressure", "times"])
    times = ctx.times if frames is None else ctx.times[:frames]
    options = render.RenderOptions(width=width, height=height, camera=camera)
    with tempfile.TemporaryDirectory() as folder:
        start = time.perf_counter()
        renderer = render.FrameRenderer(
            ctx.derived,
            ctx.mesh,
            ctx.static["arrival_time"],
            ctx.static["peak_pressure"],
            scene.target.thickness,
            times,
            options,
        )
        setup = time.perf_counter() - start
        seconds = []
        try:
            for index, t in enumerate(times):
                start = time.perf_counter()
                image = renderer.render(float(t))
                images.write_png(Path(folder) / animation.frame_name(index), image)
                seconds.append(time.perf_counter() - start)
        finally:
            renderer.close()
        start = time.perf_counter()
        animation.write_movie(
            Path(folder), (images.read_png(p) for p in sorted(Path(folder).glob("frame_*.png"))), options
        )
        movie = time.perf_counter() - start
    rest = seconds[1:] or seconds
    return {
        "frames": len(seconds),
        "width": width,
        "height": height,
        "camera": camera,
        "setup_s": setup,
        "first_frame_s": seconds[0],
        "median_frame_s": statistics.median(rest),
        "movie_s": movie,
        "backend": os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "default"),
        "cores": os.cpu_count(),
    }


def measure_render(quick: bool = False) -> dict[str, Any]:
    """``seconds_per_frame`` at 1280×720 for the default scene (``quick``: three frames at
    320×240), or why it is unavailable (no headless OpenGL on this machine)."""
    wanted = {"frames": 3, "width": 320, "height": 240} if quick else {}
    try:
        result = measure_seconds_per_frame(**wanted)
    except Exception as exc:  # noqa: BLE001 - e.g. no headless OpenGL: report, don't fail
        return {"available": False, "reason": f"{type(exc).__name__}: {exc}"}
    return {"available": True, "seconds_per_frame": float(result["median_frame_s"]), "details": result}


def _render_in_fresh_process(frames: int, width: int, height: int, workers: int, one_core: bool) -> dict[str, Any]:
    """One render of the default scene's frames and movie in a new Python process, timed
    there from the first frame to the closed movie (VTK already imported). ``one_core``:
    that process (and all it starts: ffmpeg) confined to one CPU with ``LP_NUM_THREADS=0``
    (llvmpipe rasterises in the rendering thread: 3 % faster on one core than with one
    rasteriser thread, here); ``workers`` 0: the default (every core)."""
    import subprocess
    import sys

    env = dict(os.environ)
    confine = None
    if one_core:
        cpu = min(os.sched_getaffinity(0))

        def confine() -> None:
            # In the child before it runs Python: every thread it starts (NumPy's, VTK's,
            # llvmpipe's, ffmpeg's) inherits the one CPU.
            os.sched_setaffinity(0, {cpu})

        env["LP_NUM_THREADS"] = "0"  # rasterise in the rendering thread: the fastest on one core
    done = subprocess.run(
        [sys.executable, "-m", RENDER_RUN, str(frames), str(width), str(height), str(workers)],
        capture_output=True,
        text=True,
        env=env,
        preexec_fn=confine,
        check=False,
    )
    if done.returncode != 0:
        raise RuntimeError(f"render bench process failed ({done.returncode}): {done.stderr.strip()[-400:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


def measure_render_speedup(
    frames: int | None = None, width: int = 1280, height: int = 720, repeats: int = 5
) -> dict[str, Any]:
    """``render_speedup``: the render effect's frames and movie of the default scene (its 21
    output times at 1280×720, :func:`gpm_fields.viz.animation.render_frames`) on one core
    over the same on every core (the default workers), medians of ``repeats`` each,
    alternating, each in a fresh process as in a run (VTK imported, nothing rendered yet).

    One core: the process confined to one CPU (``sched_setaffinity``, inherited by ffmpeg)
    with ``LP_NUM_THREADS=0``, one worker. Also ``serial_s``: one worker
    unconfined, where llvmpipe alone already spreads a frame over the cores, and
    ``speedup_over_serial`` (serial_s over all_cores_s)."""
    cores = len(os.sched_getaffinity(0))
    frames = 0 if frames is None else int(frames)
    runs = {"one_core": [], "serial": [], "all_cores": []}
    methods = set()
    for _ in range(repeats):
        for label in runs:
            result = _render_in_fresh_process(
                frames, width, height, 1 if label != "all_cores" else 0, one_core=label == "one_core"
            )
            runs[label].append(result["seconds"])
            if label == "all_cores":
                methods.add(result["start_method"])
    one, serial, many = (statistics.median(runs[k]) for k in ("one_core", "serial", "all_cores"))
    return {
        "render_speedup": one / many,
        "one_core_s": one,
        "serial_s": serial,
        "all_cores_s": many,
        "speedup_over_serial": serial / many,
        "cores": cores,
        "start_method": sorted(methods),
        "frames": frames or 21,
        "width": width,
        "height": height,
        "repeats": repeats,
        "seconds": runs,
    }


def measure_render_memory(
    frames: int = 500, baseline_frames: int = 20, width: int = 320, height: int = 180
) -> dict[str, Any]:
    """``render_memory_500_vs_20``: peak resident memory (``ru_maxrss``) of a fresh process
    rendering ``frames`` frames and their movie at width×height px (one worker) over that
    of one rendering ``baseline_frames``; also the difference in MB. Frames kept in memory
    would add width·height·3 bytes each (0.17 MB at 320×180: 83 MB for 500)."""
    import subprocess
    import sys

    peaks = {}
    for n in (baseline_frames, frames):
        done = subprocess.run(
            [sys.executable, "-m", PEAK_RSS, str(n), str(width), str(height)],
            capture_output=True,
            text=True,
            check=True,
        )
        peaks[n] = int(done.stdout.split()[-1]) / 1024.0  # ru_maxrss is in KiB on Linux
    return {
        "render_memory_500_vs_20": peaks[frames] / peaks[baseline_frames],
        "peak_mb": {str(k): v for k, v in peaks.items()},
        "growth_mb": peaks[frames] - peaks[baseline_frames],
        "frames": frames,
        "baseline_frames": baseline_frames,
        "width": width,
        "height": height,
        "frames_in_memory_would_add_mb": (frames - baseline_frames) * width * height * 3 / 2**20,
    }
