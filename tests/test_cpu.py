"""CPU around the frames (issue 21 item 3, issue 19 item 9): what the frames cost is recorded,
imports are shared with forked children, and the bench relates the run's CPU to the frames'."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import gpm_fields
from gpm_fields.pipeline import registry
from gpm_fields.pipeline.context import Context


def test_frames_record_their_cpu_seconds(tmp_path):
    from gpm_fields.pipeline.registry import run_effects
    from gpm_fields.viz import animation, render

    scene = gpm_fields.default_scene().updated({"mesh": {"size": 0.8}})
    ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
    run_effects(ctx, ["peak_pressure"])
    timings: dict = {}
    animation.render_frames(
        ctx.derived,
        ctx.mesh,
        ctx.static["arrival_time"],
        ctx.static["peak_pressure"],
        scene.target.thickness,
        [0.0, 0.3, 0.6],
        tmp_path,
        render.RenderOptions(width=160, height=90, movie="none"),
        timings,
        workers=1,
    )
    cpu = timings["frame_cpu_seconds"]
    assert len(cpu) == 3 and all(0.0 < c < 60.0 for c in cpu)


def test_imports_are_prepared_before_a_child_forks(tmp_path, monkeypatch):
    """An effect's ``prepare`` runs in the parent before the concurrent effects fork, so a
    child finds matplotlib/VTK imported instead of importing them again."""
    calls = []
    plots = dataclasses.replace(registry.lookup("plots"), prepare=lambda: calls.append("prepare"))
    real_lookup = registry.lookup
    monkeypatch.setattr(registry, "lookup", lambda name: plots if name == "plots" else real_lookup(name))

    class Forked:
        def __init__(self, target, ctx, effect, name):
            calls.append(f"fork {effect.name}")

        def __enter__(self):
            return self

        def __exit__(self, *exc):
            return False

        def result(self):
            return {"files": [], "info": {}, "summary": {}, "seconds": 0.0}

    monkeypatch.setattr(registry, "Child", Forked)
    scene = gpm_fields.default_scene()
    ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=tmp_path)
    registry.run_effects(ctx, ["plots"])
    assert calls == ["prepare", "fork plots"]


def test_render_and_plots_declare_what_to_prepare():
    assert registry.lookup("render").prepare is not None and registry.lookup("plots").prepare is not None


@pytest.mark.slow
def test_bench_relates_the_default_runs_cpu_to_its_frames():
    from gpm_fields.analysis import bench

    run = bench.measure_default_run(repeats=1)
    (cpu,), (frames,), (parent,) = run["cpu_seconds"], run["frames_cpu_seconds"], run["parent_cpu_seconds"]
    assert 0.0 < frames < cpu and 0.0 < parent < cpu
    assert run["default_run_cpu_over_frames"] == pytest.approx(cpu / frames)
    assert np.isfinite(run["load_average"]).all()
    assert json.dumps(run)  # plain data, for bench.json


_FORKED_RENDER_WAITS = """
import sys
import gpm_fields
from gpm_fields.pipeline.context import Context
from gpm_fields.pipeline.registry import run_effects
from gpm_fields.viz import animation, render

timeouts, fractions = [], []
real_wait_any = animation.wait_any


def recording_wait_any(children, timeout=None):
    timeouts.append(timeout)
    return real_wait_any(children, timeout)


animation.wait_any = recording_wait_any
scene = gpm_fields.default_scene().updated({"mesh": {"size": 0.8}})
ctx = Context(scene=scene, derived=gpm_fields.derive(scene), folder=None)
run_effects(ctx, ["peak_pressure"])
timings = {}
animation.render_frames(
    ctx.derived, ctx.mesh, ctx.static["arrival_time"], ctx.static["peak_pressure"], 2.2,
    [0.0, 0.2, 0.4, 0.6], sys.argv[1], render.RenderOptions(width=96, height=64, movie="none"),
    timings, progress=fractions.append, workers=2,
)
print(timings["start_method"], sorted(set(map(repr, timeouts))), fractions[-1], len(fractions))
"""


def test_the_render_parent_sleeps_until_a_worker_sends_instead_of_polling(tmp_path):
    """Forked frame workers: the parent waits for their messages without a timeout (it used
    to wake every 0.1 s to report progress); progress is still reported, once a frame."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _FORKED_RENDER_WAITS, str(tmp_path)], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    method, waits, last, count = (
        done.stdout.split()[0],
        done.stdout.split("[")[1].split("]")[0],
        *done.stdout.split()[-2:],
    )
    assert method == "fork"
    assert waits == "'None'"
    assert float(last) == 1.0 and int(count) == 4


def test_package_versions_are_read_once_a_process(monkeypatch):
    """summary.json and the report's draft both list versions: the metadata is read once."""
    from importlib import metadata

    from gpm_fields.pipeline import run

    calls = []
    real_version = metadata.version
    monkeypatch.setattr(metadata, "version", lambda name: calls.append(name) or real_version(name))
    first, second = run.versions(), run.versions()
    assert first == second and first["numpy"] == np.__version__
    assert len(calls) == len(set(calls))


def test_plot_titles_are_placed_not_searched_for():
    """Every title of the plots sits at the top of its axes by request: matplotlib's search for
    tick labels it might overlap (at every draw) was a fifth of the plots' CPU."""
    from gpm_fields.viz import plots

    scene = gpm_fields.default_scene()
    derived = gpm_fields.derive(scene)
    titled = 0
    for build in plots.PLOTS.values():
        for ax in build(scene, derived).axes:
            if ax.get_title():
                titled += 1
                assert ax._autotitlepos is False  # matplotlib's flag: set by a title's y
                assert ax.title.get_position()[1] == 1.0
    assert titled >= 6


_COLLECTIONS_DURING_PRELOAD = """
import gc
from gpm_fields.pipeline.effects import plots, render

collections = []
gc.callbacks.append(lambda phase, info: phase == "stop" and collections.append(info["generation"]))
render.preload()
plots.preload()
print(len(collections), gc.isenabled())
"""


def test_the_imports_shared_with_forked_children_run_without_garbage_collections():
    """VTK and matplotlib are imported once before the children fork, with Python's
    garbage collector paused (it ran ~390 times during them, for no garbage), and on after."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _COLLECTIONS_DURING_PRELOAD], capture_output=True, text=True, timeout=300
    )
    assert done.returncode == 0, done.stderr
    count, enabled = done.stdout.split()
    # One collection may follow each of the two preloads as the collector comes back on: the
    # objects made meanwhile (the render's VTK and colour maps, then the plots' figures).
    assert int(count) <= 2 and enabled == "True"


def test_the_collector_stays_off_when_it_was_off():
    import gc

    from gpm_fields.child import collector_paused

    gc.disable()
    try:
        with collector_paused():
            assert not gc.isenabled()
        assert not gc.isenabled()
    finally:
        gc.enable()
    with collector_paused():
        assert not gc.isenabled()
    assert gc.isenabled()


_FROZEN_AFTER_PRELOAD = """
import gc, sys
from gpm_fields import signals
from gpm_fields.pipeline.effects import render

if sys.argv[1] == "command":
    signals.install()
render.preload()
print(gc.get_freeze_count())
"""


@pytest.mark.parametrize("as_command", [True, False])
def test_the_command_freezes_the_shared_imports_for_the_collector(as_command):
    """In the command (its signal handlers installed) the objects of the shared imports go to
    the collector's permanent generation before the children fork, so no full collection
    scans them again; a library caller's collector is left as it was."""
    import subprocess
    import sys

    done = subprocess.run(
        [sys.executable, "-c", _FROZEN_AFTER_PRELOAD, "command" if as_command else "library"],
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert done.returncode == 0, done.stderr
    frozen = int(done.stdout.split()[-1])
    assert frozen > 100_000 if as_command else frozen == 0
