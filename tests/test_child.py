"""Work in forked children (:mod:`gpm_fields.child`) and effects that run beside the others
(``Effect.concurrent``: the ``plots`` effect): results, messages and errors come back, an
interrupt or an error elsewhere leaves no child behind, and what they write joins the run."""

import os
import signal
import time

import pytest

import gpm_fields
from gpm_fields.child import Child, ChildDied, can_fork
from gpm_fields.errors import GpmError
from gpm_fields.pipeline import registry
from gpm_fields.pipeline.context import Context

pytestmark = pytest.mark.skipif(not can_fork(), reason="needs fork (Linux)")


def _gone(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    return False


def test_result_and_messages_come_back_in_order():
    seen = []

    def work(send, n):
        for i in range(n):
            send(("step", i))
        return os.getpid(), sum(range(n))

    with Child(work, 5, on_message=seen.append) as child:
        pid, total = child.result()
    assert pid != os.getpid() and total == 10
    assert seen == [("step", i) for i in range(5)]
    assert _gone(pid)


def test_the_childs_exception_is_raised_here():
    def work(send):
        raise FileNotFoundError(2, "No such file or directory", "/nowhere/x")

    with Child(work) as child, pytest.raises(FileNotFoundError) as error:
        child.result()
    assert error.value.filename == "/nowhere/x"


def test_an_exception_that_does_not_pickle_becomes_a_gpm_error():
    class Local(Exception):  # local classes do not pickle
        pass

    def work(send):
        raise Local("inner detail")

    with Child(work, name="probe") as child, pytest.raises(GpmError, match="probe failed: Local: inner detail"):
        child.result()


def test_a_child_that_dies_says_so():
    def work(send):
        os.kill(os.getpid(), signal.SIGKILL)

    with Child(work, name="doomed") as child, pytest.raises(ChildDied, match=r"doomed ended .*exit code -9"):
        child.result()


def test_done_does_not_block_and_leaving_the_block_kills_the_child():
    def work(send):
        send(os.getpid())
        time.sleep(60)

    pids = []
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        with Child(work, on_message=pids.append) as child:
            while not pids:
                assert child.done(timeout=0.05) is False
            raise KeyboardInterrupt
    assert time.perf_counter() - started < 10
    assert pids and _gone(pids[0])


def test_a_child_ignores_ctrl_c_and_takes_sigterm_by_default():
    def work(send):
        return signal.getsignal(signal.SIGINT), signal.getsignal(signal.SIGTERM)

    with Child(work) as child:
        assert child.result() == (signal.SIG_IGN, signal.SIG_DFL)


# --- effects that run beside the others ---------------------------------------------------------


def _context(tmp_path):
    scene = gpm_fields.default_scene()
    return Context(scene=scene, derived=gpm_fields.derive(scene), folder=tmp_path)


def _beside_effect(run, name="probe_beside", needs=()):
    return registry.Effect(name, "test", run, needs=needs, concurrent=True, selectable=False)


def _inline_effect(run, name="probe_inline"):
    return registry.Effect(name, "test", run, selectable=False)


def test_a_concurrent_effect_runs_in_a_child_and_its_files_join_the_run(tmp_path, monkeypatch):
    def beside(ctx):
        path = ctx.folder / "beside.txt"
        path.write_text("x")
        ctx.files.append(path)
        ctx.info["beside_pid"] = os.getpid()
        ctx.summary["beside"] = {"ok": True}

    def inline(ctx):
        ctx.info["inline_pid"] = os.getpid()

    monkeypatch.setitem(registry.STEPS, "probe_beside", _beside_effect(beside))
    monkeypatch.setitem(registry.STEPS, "probe_inline", _inline_effect(inline))
    ctx = _context(tmp_path)
    ran = registry.run_effects(ctx, ["probe_inline", "probe_beside"])
    assert ran == ["probe_inline", "probe_beside"]
    assert ctx.info["inline_pid"] == os.getpid() != ctx.info["beside_pid"]
    assert ctx.files == [tmp_path / "beside.txt"] and ctx.summary == {"beside": {"ok": True}}
    assert set(ctx.timings) == {"probe_inline", "probe_beside"}


def test_without_a_folder_a_concurrent_effect_runs_in_turn(monkeypatch):
    monkeypatch.setitem(registry.STEPS, "probe_beside", _beside_effect(lambda ctx: ctx.info.update(pid=os.getpid())))
    ctx = _context(None)
    registry.run_effects(ctx, ["probe_beside"])
    assert ctx.info["pid"] == os.getpid()


def test_a_concurrent_effect_starts_as_soon_as_its_needs_are_done(monkeypatch):
    effects = {
        "a": _inline_effect(None, "a"),
        "b": _inline_effect(None, "b"),
        "late": _beside_effect(None, "late", needs=("a",)),
        "early": _beside_effect(None, "early"),
    }
    for name, effect in effects.items():
        monkeypatch.setitem(registry.STEPS, name, effect)
    order = registry._concurrent_first(["a", "b", "late", "early"], {"late", "early"}, ())
    assert order == ["early", "a", "late", "b"]
    assert {name: effects[name].concurrent for name in order} == {"early": True, "a": False, "late": True, "b": False}


def test_an_effect_that_another_needs_does_not_run_beside(tmp_path, monkeypatch):
    monkeypatch.setitem(registry.STEPS, "probe_beside", _beside_effect(lambda ctx: ctx.info.update(pid=os.getpid())))
    monkeypatch.setitem(
        registry.STEPS,
        "probe_after",
        registry.Effect("probe_after", "t", None, needs=("probe_beside",), selectable=False),
    )
    ctx = _context(tmp_path)
    registry.run_effects(ctx, ["probe_after"])
    assert ctx.info["pid"] == os.getpid()


def test_a_concurrent_effect_may_not_declare_arrays():
    with pytest.raises(ValueError, match="files only"):
        registry.Effect("x", "t", None, arrays=(registry.PointArray("a", "1", "float64", "a"),), concurrent=True)


def test_the_error_of_a_concurrent_effect_fails_the_run(tmp_path, monkeypatch):
    def beside(ctx):
        raise ValueError("plots went wrong")

    monkeypatch.setitem(registry.STEPS, "probe_beside", _beside_effect(beside))
    with pytest.raises(ValueError, match="plots went wrong"):
        registry.run_effects(_context(tmp_path), ["probe_beside"])


def test_an_interrupt_elsewhere_kills_the_concurrent_effect(tmp_path, monkeypatch):
    pid_file = tmp_path / "pid"

    def beside(ctx):
        pid_file.write_text(str(os.getpid()))
        time.sleep(60)

    def inline(ctx):
        while not pid_file.exists() or not pid_file.read_text():
            time.sleep(0.01)
        raise KeyboardInterrupt

    monkeypatch.setitem(registry.STEPS, "probe_beside", _beside_effect(beside))
    monkeypatch.setitem(registry.STEPS, "probe_inline", _inline_effect(inline))
    started = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        registry.run_effects(_context(tmp_path), ["probe_beside", "probe_inline"])
    assert time.perf_counter() - started < 10
    assert _gone(int(pid_file.read_text()))


def test_plots_is_concurrent_and_its_figures_are_listed(tmp_path):
    from gpm_fields.pipeline.run import run_scene

    assert registry.lookup("plots").concurrent
    scene = gpm_fields.default_scene().updated({"effects": ["plots", "jim"]})
    result = run_scene(scene, tmp_path / "out")
    plots = sorted(p for p in result.summary["files"] if p.startswith("plots/"))
    assert len(plots) == 6 and all((tmp_path / "out" / p).stat().st_size > 10_000 for p in plots)
    assert result.summary["timings"]["plots"] > 0
