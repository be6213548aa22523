"""Effect ``render``: frames of the cut-open projectile and the GPM front, and a movie.

Owns the scene's ``[render]`` section. VTK is imported only when it runs.
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ...scene.checks import boolean, choice, count, number
from ...scene.schema import Key
from ...viz.render import CAMERAS, MOVIES
from ..context import Context
from ..registry import Effect

#: The ``[render]`` section of a scene (frame size in px, camera, colours, movie).
RENDER_KEYS: dict[str, Key] = {
    "width": Key(count(64, 7680), 1280, "px", "frame width of the render effect's PNGs and movie"),
    "height": Key(count(64, 4320), 720, "px", "frame height"),
    "camera": Key(
        choice(*CAMERAS),
        "iso",
        doc="fixed camera: 'iso' (the section nearly face-on, from 25° towards the impact side "
        "and 15° above, the shell's depth beside it), 'side' (the section through the axis "
        "face-on) or 'top' (from above)",
    ),
    "colormap": Key(
        choice(
            *[
                name + tail
                for name in (
                    "viridis",
                    "plasma",
                    "inferno",
                    "magma",
                    "cividis",
                    "turbo",
                    "jet",
                    "coolwarm",
                    "hot",
                    "YlOrRd",
                    "Reds",
                    "gray",
                )
                for tail in ("", "_r")
            ]
        ),
        "viridis",
        doc="matplotlib colour map of the peak pressure (GPa); '_r' reverses it",
    ),
    "show_front": Key(boolean, True, doc="draw the GPM front as an outline: its trace on the section and its rims"),
    "show_plate": Key(boolean, True, doc="draw the target plate (impact face at x = -V0 t)"),
    "show_edges": Key(boolean, False, doc="draw the mesh edges on the projectile"),
    "fps": Key(count(1, 120), 5, "1/s", "movie frames per second (5: the default 21 frames last 4.2 s)"),
    "movie": Key(
        choice(*MOVIES), "mp4", doc="movie of the frames: 'mp4' (front.gif if ffmpeg is missing), 'gif' or 'none'"
    ),
    "plate_extent": Key(
        number(0.1, 100.0, unit="× R"), 1.3, "1 (× R)", "half-size of the drawn plate in y and z, as a multiple of R"
    ),
    "resolution": Key(count(8, 512), 64, doc="points along the drawn front and per half turn of the sphere"),
    "workers": Key(
        count(1, 256),
        None,
        doc="processes rendering frames (default: every core); frames are the same whatever the number",
    ),
}


def render(ctx: Context) -> None:
    """Frames and movie of the run's output times into its folder; ``info["render"]`` says how."""
    from ...viz.animation import render_frames
    from ...viz.labels import caption
    from ...viz.render import RenderOptions

    if ctx.folder is None or ctx.mesh is None or ctx.times is None:
        raise RuntimeError("render: the effect writes files and needs a run folder, a mesh and output times")
    options = RenderOptions.from_scene(ctx.scene)
    timings: dict[str, Any] = {}
    ctx.files.extend(
        render_frames(
            ctx.derived,
            ctx.mesh,
            ctx.static["arrival_time"],
            ctx.static["peak_pressure"],
            ctx.scene.target.thickness,
            ctx.times,
            ctx.folder,
            options,
            timings,
            progress=ctx.report("rendering"),
            workers=options.workers,
            caption=caption(ctx.scene, ctx.derived),
        )
    )
    seconds = timings["frame_seconds"] or [float("nan")]
    ctx.info["render"] = {
        "frames": len(timings["frame_seconds"]),
        "first_frame_seconds": seconds[0],
        "median_frame_seconds": float(np.median(seconds)),
        "movie_seconds": timings["movie_seconds"],
        "workers": timings["workers"],
        "start_method": timings["start_method"],
        "backend": os.environ.get("VTK_DEFAULT_OPENGL_WINDOW", "default"),
    }
    # In summary.json's timings: what the frames themselves cost, against which the run's
    # CPU is measured (bench default_run_cpu_over_frames).
    ctx.timings["render_frames_cpu"] = float(sum(timings["frame_cpu_seconds"]))


def preload() -> None:
    from ...viz.render import preload as preload_vtk

    preload_vtk()


EFFECT = Effect(
    "render",
    "frames/frame_NNNN.png per output time and front.mp4 (front.gif without ffmpeg): the cut-open "
    "projectile coloured by peak pressure (GPa) where the front has passed, the front and the plate; "
    "see [render]",
    render,
    needs=("peak_pressure", "times"),
    files=("frames/frame_*.png", "front.mp4", "front.gif"),
    schema={"render": RENDER_KEYS},
    order=60,
    prepare=preload,  # VTK and matplotlib's colour maps once, before the plots child forks
)
