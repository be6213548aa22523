"""The frames of a run, rendered on the machine's cores, and the movie assembled from them.

:func:`render_frames` renders one PNG per output time into ``frames/`` on ``workers``
processes, each with its own :class:`~gpm_fields.viz.render.FrameRenderer`, each taking
the next frame not yet taken until none is left, so a slow worker never holds the others
up. Where it is safe (Linux, and no OpenGL driver loaded in this process yet: a child
forked after that would inherit llvmpipe's state without its threads) the workers are
forked children — they start at once with VTK already imported, and this process only
assembles the movie, so it never opens a context and can fork again next time. Else this
process renders too, beside ``workers − 1`` helpers started with ``spawn``. Each worker's
llvmpipe uses the cores over the workers (``LP_NUM_THREADS``, unless set), so workers do
not fight over cores. Every worker renders the same scene with the same code at the same
size, so a frame is the same bit for bit whoever renders it.

The frames are not kept: each is written as a PNG when rendered, and fed to the movie in
order while the rendering goes on — this process's own frames as it renders them, forked
workers' as they send their pixels, spawned helpers' from their PNGs once complete; frames
that arrive ahead of their turn wait, at most 64 MB of them (:class:`_InOrder`). The movie
is ``front.mp4`` through imageio-ffmpeg's writer (frames piped one by one to an ffmpeg
process, which encodes meanwhile), or ``front.gif`` (when ffmpeg is missing or the scene
asks for it) by :class:`GifWriter`, which writes each frame as it comes. Peak memory does
not grow with the number of frames.

Units: frame sizes in px, times in µs, durations in s.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import os
import queue
import sys
import time
from pathlib import Path

import numpy as np

from ..child import Child, ChildDied, can_fork, wait_any
from .headless import opengl_started
from .images import GifWriter, read_png, write_png
from .render import FrameRenderer, RenderOptions, preload

FRAMES_FOLDER = "frames"
MOVIE_STEM = "front"


def frame_name(index: int) -> str:
    return f"frame_{index:04d}.png"


def default_workers() -> int:
    """The cores this process may run on (at least 1)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


# --- PNG and movie files -----------------------------------------------------------------------


def ffmpeg_available() -> bool:
    try:
        import imageio_ffmpeg

        return Path(imageio_ffmpeg.get_ffmpeg_exe()).exists()
    except (ImportError, RuntimeError):
        return False


#: libx264's settings for the movie. 'ultrafast' at rate factor 17 takes ~40 % less CPU than
#: the 'veryfast' + 'animation' at 15 it replaces (0.25 s against 0.41 s for the default 21
#: frames, one process, load 3) for the same look: against the rendered frames its SSIM is
#: 0.99526 (0.99522 before) and its PSNR 62.4 dB (60.1 dB), where yuv420p's halved colour
#: resolution is what limits both; the file is ~2× larger (~270 kB for the 21 frames).
MOVIE_X264 = ("-preset", "ultrafast", "-crf", "17")


def _even(image: np.ndarray) -> np.ndarray:
    """Pad to even width and height by repeating the last row/column (yuv420p needs it)."""
    h, w = image.shape[:2]
    if h % 2 == 0 and w % 2 == 0:
        return image
    return np.pad(image, ((0, h % 2), (0, w % 2), (0, 0)), mode="edge")


class MovieSink:
    """The movie, fed one frame at a time: ``front.mp4`` (imageio-ffmpeg's writer, which pipes
    each frame to an ffmpeg process as it comes) when ``options.movie`` is "mp4" and ffmpeg is
    there, else ``front.gif`` (:class:`GifWriter`); nothing for "none". ``close()`` returns
    the path, or None when there is no movie or no frame came."""

    def __init__(self, folder: Path, options: RenderOptions):
        self.path = None
        self._writer = None
        if options.movie == "none":
            return
        self._mp4 = options.movie == "mp4" and ffmpeg_available()
        self.path = Path(folder) / f"{MOVIE_STEM}.{'mp4' if self._mp4 else 'gif'}"
        self._fps = options.fps
        self._frames = 0

    def append(self, image: np.ndarray) -> None:
        if self.path is None:
            return
        if self._mp4:
            image = np.ascontiguousarray(_even(image))
            if self._writer is None:
                self._writer = _mp4_writer(self.path, image.shape, self._fps)
            self._writer.send(image)
        else:
            if self._writer is None:
                self._writer = GifWriter(self.path, 1000.0 / self._fps)
            self._writer.append(image)
        self._frames += 1

    def close(self) -> Path | None:
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        return self.path if self.path is not None and self._frames else None


def _mp4_writer(path: Path, shape: tuple[int, ...], fps: int):
    """imageio-ffmpeg's frame writer (a generator, primed) piping (h, w, 3|4) uint8 frames to an
    ffmpeg process encoding ``path`` with libx264 (:data:`MOVIE_X264`), yuv420p, ``fps``
    frames per second. Called directly, not through ``imageio.v2.get_writer``: that imports
    imageio's plugin registry and Pillow's image plugins (~30 ms of the run's CPU) to reach
    this same writer with the same arguments."""
    import imageio_ffmpeg

    height, width, channels = shape
    writer = imageio_ffmpeg.write_frames(
        str(path),
        (width, height),
        pix_fmt_in={3: "rgb24", 4: "rgba"}[channels],
        pix_fmt_out="yuv420p",
        fps=fps,
        quality=None,  # the rate factor is in MOVIE_X264
        codec="libx264",
        macro_block_size=1,
        ffmpeg_log_level="error",
        output_params=list(MOVIE_X264),
    )
    writer.send(None)  # starts ffmpeg
    return writer


def write_movie(folder: Path, frames, options: RenderOptions) -> Path | None:
    """Write the frames (an iterable, consumed once) as ``front.mp4`` (or ``front.gif``),
    per ``options.movie``; the path, or None for ``movie = "none"`` or no frames."""
    sink = MovieSink(folder, options)
    try:
        for image in frames:
            sink.append(image)
    finally:
        path = sink.close()
    return path


class _InOrder:
    """Feeds the movie the frames in order while they are being rendered, holding few.

    :meth:`offer` says frame ``index`` is written, with its image (this process's own, or
    one a forked worker sent) or without (read from its PNG when its turn comes; a PNG
    appears under its name only when complete). Frames ahead of their turn wait with
    their images up to ``keep_bytes`` in all, beyond which only their index waits.
    :meth:`poll_files` takes every PNG written meanwhile (spawned helpers send nothing)."""

    def __init__(self, sink: MovieSink, frames_dir: Path, n: int, keep_bytes: int = 64 * 2**20):
        self.sink, self.frames_dir, self.n, self.next = sink, frames_dir, n, 0
        self.keep_bytes = keep_bytes
        self._waiting: dict[int, np.ndarray | None] = {}
        self._kept = 0

    def offer(self, index: int, image: np.ndarray | None = None) -> None:
        if index >= self.next and index not in self._waiting:
            if image is not None and index != self.next and self._kept + image.nbytes > self.keep_bytes:
                image = None
            self._waiting[index] = image
            self._kept += 0 if image is None else image.nbytes
        self._feed()

    def poll_files(self) -> None:
        for index in range(self.next, self.n):
            if index not in self._waiting and not (self.frames_dir / frame_name(index)).exists():
                break
            self._waiting.setdefault(index, None)
        self._feed()

    def _feed(self) -> None:
        while self.next in self._waiting:
            image = self._waiting.pop(self.next)
            if image is None:
                image = read_png(self.frames_dir / frame_name(self.next))
            else:
                self._kept -= image.nbytes
            self.sink.append(image)
            self.next += 1


class _SendFrames:
    """A forked worker's side of :class:`_InOrder`: each frame written goes to the parent
    with its pixels (cheaper than the parent decoding its PNG again)."""

    def __init__(self, send):
        self.send = send

    def offer(self, index: int, image: np.ndarray | None = None) -> None:
        self.send((index, image))


# --- the frames, on several cores ---------------------------------------------------------------


def _take(counter, total: int) -> int | None:
    """The next frame index nobody has taken yet, or None when all are taken."""
    with counter.get_lock():
        index = counter.value
        if index >= total:
            return None
        counter.value = index + 1
    return index


def _render_share(job: dict, counter, progress=None, movie=None, renderer=None) -> dict[int, tuple[float, float]]:
    """Render frames taken from ``counter`` until none is left; {index: (wall seconds, CPU
    seconds of this process's threads: VTK, llvmpipe and the PNG)}. Each PNG is
    written under a temporary name and renamed, so a PNG under its own name is complete, then
    offered to ``movie`` (an :class:`_InOrder` or :class:`_SendFrames`). ``renderer``: a
    :class:`FrameRenderer` of ``job`` that has not rendered yet (a forked worker's copy of its
    parent's); None builds one. Closed when done."""
    renderer = renderer if renderer is not None else FrameRenderer(**job["renderer"])
    times, frames_dir = job["times"], Path(job["frames_dir"])
    seconds: dict[int, tuple[float, float]] = {}
    try:
        while (index := _take(counter, len(times))) is not None:
            start, cpu = time.perf_counter(), time.process_time()
            image = renderer.render(float(times[index]))
            path = frames_dir / frame_name(index)
            partial = frames_dir / f".{path.name}.{os.getpid()}.tmp"
            write_png(partial, image)
            os.replace(partial, path)
            seconds[index] = (time.perf_counter() - start, time.process_time() - cpu)
            if movie is not None:
                movie.offer(index, image)
            del image
            if progress is not None:
                progress(min(counter.value, len(times)) / len(times))
    finally:
        renderer.close()
    return seconds


def _forked_share(send, job: dict, counter, threads: int, renderer) -> dict[int, tuple[float, float]]:
    """A forked frame worker (:class:`gpm_fields.child.Child`). ``threads``: the cores
    llvmpipe may use in this worker (unless ``LP_NUM_THREADS`` says otherwise): the
    cores over the workers, so the workers do not fight over them. With one core it
    rasterises in the worker's own thread (``LP_NUM_THREADS=0``): handing each frame to a
    rasteriser thread made frames ~15 % slower with every core busy."""
    os.environ.setdefault("LP_NUM_THREADS", str(threads if threads > 1 else 0))
    return _render_share(job, counter, movie=_SendFrames(send), renderer=renderer)


def _render_forked(job: dict, workers: int, progress, movie: _InOrder) -> dict[int, tuple[float, float]]:
    """``workers`` forked children render the frames; this process feeds the movie the
    frames in order as they are written, and reports progress. It opens no OpenGL
    context itself, so the next render in this process can fork again: it builds the
    workers' :class:`FrameRenderer` (the cut-open surfaces, the actors, the camera: ~0.13 s of
    CPU) once, before the fork, and renders nothing with it; each worker's first frame opens
    that worker's own context."""
    preload()  # VTK's modules imported once here, not in every worker: they fork with them
    renderer = FrameRenderer(**job["renderer"])
    try:
        return _forked_workers(job, workers, progress, movie, renderer)
    finally:
        renderer.close()


def _forked_workers(job: dict, workers: int, progress, movie: _InOrder, renderer) -> dict[int, tuple[float, float]]:
    """The ``workers`` forked children of :func:`_render_forked`, each with its copy of ``renderer``."""
    counter = multiprocessing.get_context("fork").Value("l", 0)
    n = len(job["times"])
    threads = max(1, default_workers() // workers)
    seconds: dict[int, tuple[float, float]] = {}
    received = [0]  # frames the workers have sent (each is written before it is sent)

    def take_frame(frame) -> None:
        received[0] += 1
        movie.offer(*frame)
        if progress is not None:
            progress(min(received[0], n) / max(n, 1))

    with contextlib.ExitStack() as stack:
        pending = [
            stack.enter_context(
                Child(
                    _forked_share,
                    job,
                    counter,
                    threads,
                    renderer,
                    name="gpm-fields frame worker",
                    on_message=take_frame,
                )
            )
            for _ in range(workers)
        ]
        while pending:
            # Asleep until a worker sends a frame or its result (or dies): no polling.
            for child in wait_any(pending, timeout=None):
                pending.remove(child)
                try:
                    seconds.update(child.result())
                except ChildDied as died:
                    raise RuntimeError(f"render: a frame worker died (exit code {died.exitcode})") from None
    return seconds


def _worker(job: dict, counter, results) -> None:
    """A helper process: render its share, then put ("ok", {index: seconds}) or
    ("error", traceback text) on ``results``."""
    try:
        results.put(("ok", _render_share(job, counter)))
    except BaseException:  # noqa: BLE001 - reported to the parent, which raises it
        import traceback

        results.put(("error", traceback.format_exc()))


@contextlib.contextmanager
def _main_module_hidden():
    """Start helpers without re-running the caller's main script in them: 'spawn' imports
    ``__main__`` in every child (a script without an ``if __name__ == "__main__"`` guard
    would start its run again); the helpers need nothing from it."""
    main = sys.modules.get("__main__")
    saved = {name: getattr(main, name) for name in ("__file__", "__spec__") if hasattr(main, name)}
    try:
        for name in saved:
            setattr(main, name, None) if name == "__spec__" else delattr(main, name)
        yield
    finally:
        for name, value in saved.items():
            setattr(main, name, value)


def _render_spawned(job: dict, workers: int, progress, movie: _InOrder) -> dict[int, tuple[float, float]]:
    """The frames rendered by this process and ``workers - 1`` spawned helpers."""
    context = multiprocessing.get_context("spawn")
    counter = context.Value("l", 0)
    results = context.Queue()
    helpers = [context.Process(target=_worker, args=(job, counter, results), daemon=True) for _ in range(workers - 1)]
    seconds: dict[int, tuple[float, float]] = {}
    try:
        # Helpers first: their start-up (imports, OpenGL) overlaps this process's frames.
        with _main_module_hidden():
            for helper in helpers:
                helper.start()
        seconds.update(_render_share(job, counter, progress, movie))
        for _ in helpers:
            while True:
                try:
                    status, value = results.get(timeout=0.05)
                    break
                except queue.Empty:
                    movie.poll_files()  # encode what the helpers have finished meanwhile
                    if not any(h.is_alive() for h in helpers) and results.empty():
                        codes = [h.exitcode for h in helpers]
                        raise RuntimeError(f"render: a frame worker died (exit codes {codes})") from None
            if status == "error":
                raise RuntimeError(f"render: a frame worker failed:\n{value}")
            seconds.update(value)
    finally:
        for helper in helpers:
            if helper.is_alive():
                helper.terminate()
            helper.join(timeout=5.0)
    return seconds


def start_method(workers: int) -> str:
    """How :func:`render_frames` starts ``workers`` frame workers here: "none" (one worker,
    or a daemonic process such as a ``multiprocessing.Pool`` worker: this process renders),
    "fork" (Linux, no OpenGL driver loaded in this process yet: every worker a forked child,
    this process only assembles the movie) or "spawn" (this process and ``workers - 1``
    spawned helpers)."""
    if workers <= 1 or multiprocessing.current_process().daemon:  # a daemon may not start children
        return "none"
    return "fork" if can_fork() and not opengl_started() else "spawn"


def render_frames(
    derived,
    mesh,
    arrival_time,
    peak_pressure,
    thickness,
    times,
    folder,
    options: RenderOptions | None = None,
    timings: dict | None = None,
    progress=None,
    workers: int | None = None,
    caption: str = "",
) -> list[Path]:
    """Render one PNG per output time into ``folder/frames/`` and the movie into ``folder``.

    Parameters
    ----------
    derived, mesh, arrival_time, peak_pressure, thickness, times, options, caption :
        as for :class:`~gpm_fields.viz.render.FrameRenderer` (µs, mm, GPa).
    folder : the run's folder.
    timings : if given, receives ``frame_seconds`` (s per frame, in frame order),
        ``frame_cpu_seconds`` (CPU s per frame: render, read-back and PNG, with the
        rasteriser's threads),
        ``movie_seconds``, ``workers`` (processes that rendered) and ``start_method``
        (:func:`start_method`).
    progress : called with the fraction of frames done, in [0, 1].
    options : the render settings; None for the defaults.
    workers : processes rendering frames (default :func:`default_workers`, never more than
        the frames); 1 renders here only. Several are forked children where that is safe
        (then this process opens no OpenGL context and only assembles the movie), else
        this process and spawned helpers (:func:`start_method`).

    Returns the written paths (frames in order, then the movie).
    """
    options = options if options is not None else RenderOptions()
    folder = Path(folder)
    frames_dir = folder / FRAMES_FOLDER
    frames_dir.mkdir(parents=True, exist_ok=True)
    times = np.asarray(times, dtype=float)
    n = len(times)
    workers = max(1, min(int(workers or default_workers()), n or 1))
    method = start_method(workers)
    workers = 1 if method == "none" else workers
    job = {
        "renderer": {
            "derived": derived,
            "mesh": mesh,
            "arrival_time": np.asarray(arrival_time),
            "peak_pressure": np.asarray(peak_pressure),
            "thickness": float(thickness),
            "times": times,
            "options": options,
            "caption": caption,
        },
        "times": times,
        "frames_dir": str(frames_dir),
    }
    sink = MovieSink(folder, options)
    feeder = _InOrder(sink, frames_dir, n)
    try:
        if method == "none":
            counter = multiprocessing.get_context("spawn").Value("l", 0)
            seconds = _render_share(job, counter, progress, feeder)
        else:
            seconds = (_render_forked if method == "fork" else _render_spawned)(job, workers, progress, feeder)
        written = [frames_dir / frame_name(i) for i in range(n)]
        missing = [p.name for p in written if not p.exists()]
        if missing:
            raise RuntimeError(f"render: frames not written: {missing[:3]} … ({len(missing)})")
        start = time.perf_counter()
        feeder.poll_files()  # the frames not yet encoded
    finally:
        movie = sink.close()
    if timings is not None:
        timings["frame_seconds"] = [seconds[i][0] for i in range(n)]
        timings["frame_cpu_seconds"] = [seconds[i][1] for i in range(n)]
        timings["movie_seconds"] = time.perf_counter() - start
        timings["workers"] = workers
        timings["start_method"] = method
    return written + ([movie] if movie else [])
