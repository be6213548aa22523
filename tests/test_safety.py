"""Hostile use (issue #8, #12 items 4/5/7/9, #9 item 4): data never lost, clean exits,
bounded messages and reads, read-only scenes, attenuation only where pressures are used."""

import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import gpm_fields
from gpm_fields import io as export
from gpm_fields.cli import main
from gpm_fields.errors import InputError, SceneError
from gpm_fields.pipeline import atomic
from gpm_fields.pipeline.run import run_scene
from gpm_fields.scene import Scene, default_scene, schema_sections

JIM_ONLY = {"effects": ["jim"]}
PAPER = '[projectile]\nmaterial = "al-paper"\nradius = 4.8\n[target]\nmaterial = "al-paper"\n[impact]\nvelocity = 6.7\n'
TUNGSTEN_ON_AL = (
    'name = "w-on-al"\neffects = ["arrival_time", "stage"]\n'
    '[projectile]\nmaterial = "tungsten"\nradius = 2.0\n[target]\nmaterial = "al-6061-t6"\n'
    '[impact]\nvelocity = 5.0\n[model]\nspeed = "hugoniot"\n[mesh]\nsize = 0.4\n'
    "[output]\ntimes = 3\n"
)


def small(**changes):
    base = {"effects": ["arrival_time", "jim"], "mesh": {"size": 0.8}, "output": {"times": 3, "formats": ["pvd"]}}
    base.update(changes)
    return default_scene().updated(base)


def write(path, text):
    path.write_text(text, encoding="utf-8")
    return path


def run_cli(*args, timeout=120, **kw):
    return subprocess.run(
        [sys.executable, "-m", "gpm_fields.cli", *args], capture_output=True, text=True, timeout=timeout, **kw
    )


def tree(folder):
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


# --- #8 row 1: --overwrite only replaces a gpm-fields result ---------------------------------


@pytest.mark.parametrize("summary", [None, "not json {", json.dumps({"scene": {}, "files": {}})])
def test_overwrite_refuses_a_folder_that_is_not_a_result(tmp_path, capsys, summary):
    target = tmp_path / "mine"
    target.mkdir()
    write(target / "thesis.tex", "years of work")
    if summary is not None:
        write(target / "summary.json", summary)
    before = tree(target)
    assert main(["run", "-q", "-o", str(target), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert str(target) in err and "not a gpm-fields result" in err and "also with --overwrite" in err
    assert err.count("\n") == 1
    assert tree(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mine"]


def test_overwrite_replaces_a_previous_result_and_an_empty_folder_is_used(tmp_path):
    target = tmp_path / "out"
    target.mkdir()
    first = run_scene(default_scene().updated(JIM_ONLY), target)  # empty folder: no --overwrite needed
    assert not first.up_to_date and (target / "jim.csv").is_file()
    run_scene(default_scene().updated({**JIM_ONLY, "impact.velocity": 5.0}), target, overwrite=True)
    assert json.loads((target / "summary.json").read_text())["scene"]["impact"]["velocity"] == 5.0


# --- #8 row 4: SIGTERM / SIGHUP like Ctrl-C, leftovers of dead runs removed -------------------


def _signal_in_export(monkeypatch, signum):
    real = export.FORMATS["pvd"]

    def write_then_signal(folder, *a, **k):
        (folder / "fields.pvd").write_text("half", encoding="utf-8")
        os.kill(os.getpid(), signum)
        time.sleep(5)  # the handler raises long before this ends
        raise AssertionError("the signal was not handled")

    monkeypatch.setitem(export.FORMATS._items, "pvd", dataclasses.replace(real, write=write_then_signal))


@pytest.mark.parametrize("signum, code", [(signal.SIGTERM, 143), (signal.SIGHUP, 129)])
def test_sigterm_and_sighup_unwind_like_ctrl_c(tmp_path, monkeypatch, capsys, signum, code):
    monkeypatch.setenv("GPM_FIELDS_MESH_CACHE", str(tmp_path / "cache"))  # fresh gmsh meshing in this run
    target = tmp_path / "out"
    run_scene(default_scene().updated(JIM_ONLY), target)
    before = tree(target)
    scene = write(
        tmp_path / "s.toml",
        'effects = ["arrival_time"]\n' + PAPER + '[mesh]\nsize = 0.8\n[output]\ntimes = 3\nformats = ["pvd"]\n',
    )
    _signal_in_export(monkeypatch, signum)
    old_handler = signal.getsignal(signum)
    assert main(["run", "-q", str(scene), "-o", str(target), "--overwrite"]) == code
    err = capsys.readouterr().err
    assert f"terminated by {signal.Signals(signum).name}" in err and "Traceback" not in err
    assert tree(target) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cache", "out", "s.toml"]
    assert signal.getsignal(signum) == old_handler  # main() restores what it found


def test_sigterm_from_outside_mid_run(tmp_path):
    """A real SIGTERM to a running `gpm-fields run` in another process."""
    scene = write(
        tmp_path / "s.toml",
        'effects = ["arrival_time", "timeseries"]\n'
        + PAPER
        + '[mesh]\nsize = 0.5\n[output]\ntimes = 10000\nformats = ["pvd"]\n',
    )
    proc = subprocess.Popen(
        [sys.executable, "-m", "gpm_fields.cli", "run", "-q", str(scene), "-o", str(tmp_path / "out")],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and not list(tmp_path.glob(".out.new-*/fields")):
        time.sleep(0.05)
    time.sleep(0.3)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 143, err
    assert "terminated by SIGTERM" in err and "Traceback" not in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def _dead_pid():
    proc = subprocess.run([sys.executable, "-c", "import os; print(os.getpid())"], capture_output=True, text=True)
    return int(proc.stdout)


def test_next_run_removes_leftovers_of_dead_runs_only(tmp_path):
    target = tmp_path / "out"
    run_scene(default_scene().updated(JIM_ONLY), target)
    dead, live = _dead_pid(), os.getppid()
    for name in (
        f".out.new-{dead}-0123abcd",
        f".out.old-{dead}-4567abcd",
        f".out.new-{live}-89abcdef",
        f".other.new-{dead}-0123abcd",
    ):
        (tmp_path / name).mkdir()
        write(tmp_path / name / "big.h5", "x" * 100)
    run_scene(default_scene().updated({**JIM_ONLY, "impact.velocity": 5.0}), target, overwrite=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == [
        f".other.new-{dead}-0123abcd",
        f".out.new-{live}-89abcdef",
        "out",
    ]


def test_a_swap_killed_between_its_renames_gets_its_old_result_back(tmp_path):
    target = tmp_path / "out"
    run_scene(default_scene().updated(JIM_ONLY), target)
    before = tree(target)
    os.rename(target, tmp_path / f".out.old-{_dead_pid()}-0123abcd")  # as a kill between the two renames leaves it
    with pytest.raises(InputError, match="already holds a result"):
        run_scene(default_scene().updated({**JIM_ONLY, "impact.velocity": 5.0}), target)
    assert tree(target) == before


# --- #8 row 7: symbolic links, long names -----------------------------------------------------


def test_symlinked_target_is_refused(tmp_path, capsys):
    real = tmp_path / "real"
    run_scene(default_scene().updated(JIM_ONLY), real)
    before = tree(real)
    link = tmp_path / "link"
    link.symlink_to(real)
    assert main(["run", "-q", "-o", str(link), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "symbolic link" in err and str(link) in err and "pass the real folder" in err and str(real) in err
    assert link.is_symlink() and tree(real) == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link", "real"]


def test_dangling_symlink_target_is_a_clear_error(tmp_path, capsys):
    link = tmp_path / "link"
    link.symlink_to(tmp_path / "gone")
    assert main(["run", "-q", "-o", str(link)]) == 2
    err = capsys.readouterr().err
    assert "symbolic link" in err and "does not exist" in err and "Traceback" not in err
    assert link.is_symlink() and sorted(p.name for p in tmp_path.iterdir()) == ["link"]


@pytest.mark.parametrize("name", ["r" * 240, "é" * 127])  # 240 and 254 bytes
def test_long_folder_names_fit_name_max(tmp_path, name):
    target = tmp_path / name
    assert len(os.fsencode(target.name)) <= 255
    sibling = atomic._temporary_sibling(target, "new")
    assert len(os.fsencode(atomic._owner_file(sibling).name)) <= 255
    res = run_scene(default_scene().updated(JIM_ONLY), target)
    assert res.folder == target and (target / "jim.csv").is_file()
    run_scene(default_scene().updated({**JIM_ONLY, "impact.velocity": 5.0}), target, overwrite=True)
    assert [p.name for p in tmp_path.iterdir()] == [name]


# --- #8 row 8: huge numbers, deep nests, unbounded reads ------------------------------------------


def _numeric_keys():
    keys = []
    for section, table in schema_sections().items():  # effects add sections ([render] …)
        for name, key in table.items():
            allowed = getattr(key.check, "allowed", "")
            if isinstance(allowed, str) and allowed.startswith(("number", "whole number", "a count")):
                keys.append((section, name))
    return keys + [("model", "attenuation.a"), ("model", "attenuation.b")]


@pytest.mark.parametrize("section, name", _numeric_keys())
def test_a_400_digit_integer_names_the_key(section, name):
    raw = {
        "projectile": {"material": "al-paper", "radius": 4.8},
        "target": {"material": "al-paper"},
        "impact": {"velocity": 6.7},
    }
    if name == "speed_value":
        raw["model"] = {"speed": "given"}
    if name.startswith("attenuation."):
        raw["model"] = {"attenuation": {"a": 9.0, "b": 0.4}}
        raw["model"]["attenuation"][name[-1]] = 10**400
    else:
        raw.setdefault(section, {})[name] = 10**400
    with pytest.raises(SceneError, match=rf"{section}\.{name} = 1000000000… \(an integer of 401 digits\)"):
        Scene.from_dict(raw)


def test_a_400_digit_integer_in_a_file_exits_2(tmp_path, capsys):
    scene = write(tmp_path / "s.toml", PAPER.replace("radius = 4.8", "radius = " + "9" * 400))
    assert main(["info", str(scene)]) == 2
    err = capsys.readouterr().err
    assert "projectile.radius = 9999999999… (an integer of 400 digits)" in err and len(err) < 300


def test_a_material_key_with_a_huge_integer(tmp_path):
    raw = {
        "projectile": {"material": "mine", "radius": 4.8},
        "target": {"material": "al-paper"},
        "impact": {"velocity": 6.7},
        "materials": {"mine": {"density": 10**400, "c0": 5.0, "s": 1.3}},
    }
    with pytest.raises(SceneError, match=r"materials\.mine\.density = 1000000000…"):
        Scene.from_dict(raw)


def test_deep_nests_exit_2(tmp_path, capsys):
    deep = write(tmp_path / "deep.toml", PAPER + "[render]\nwidth = " + "[" * 100_000 + "]" * 100_000 + "\n")
    assert main(["info", str(deep)]) == 2
    assert "nested too deep" in capsys.readouterr().err
    nest: list = []
    for _ in range(100_000):
        nest = [nest]
    with pytest.raises(SceneError, match="nested more than 16 levels"):
        Scene.from_dict({"effects": nest})
    with pytest.raises(SceneError, match="nested more than 16 levels"):
        default_scene().updated({"output.times": nest})


@pytest.mark.parametrize("special", ["/dev/zero", "/dev/urandom", "fifo", "folder"])
def test_scene_files_must_be_regular(tmp_path, special):
    path = special
    if special == "fifo":
        path = str(tmp_path / "pipe.toml")
        os.mkfifo(path)
    elif special == "folder":
        path = str(tmp_path)
    out = run_cli("info", path, timeout=30)
    assert out.returncode == 2 and "not a regular file" in out.stderr and "Traceback" not in out.stderr


def test_scene_files_are_read_with_a_size_limit(tmp_path, capsys):
    big = write(tmp_path / "big.toml", PAPER + ("# padding\n" * 500_000))
    assert big.stat().st_size > 4 * 2**20
    assert main(["info", str(big)]) == 2
    assert "at most 4 MiB" in capsys.readouterr().err


# --- #8 row 10: messages quote values shortened ----------------------------------------------------


def test_a_5e6_entry_output_times_is_shortened():
    with pytest.raises(SceneError) as caught:
        default_scene().updated({"output.times": [0.1] * 5_000_000})
    message = str(caught.value)
    assert len(message) < 400 and "… (5000000 items)" in message and message.startswith("output.times = [0.1")


def test_long_strings_and_names_are_shortened(tmp_path, capsys):
    scene = write(tmp_path / "s.toml", PAPER.replace('"al-paper"\nradius', '"' + "x" * 100_000 + '"\nradius', 1))
    assert main(["info", str(scene)]) == 2
    err = capsys.readouterr().err
    assert len(err) < 1000 and "(100000 characters)" in err
    with pytest.raises(SceneError) as caught:
        default_scene().updated({"k" * 10**6: 1})
    assert len(str(caught.value)) < 500


def test_shorten_bounds_every_value():
    from gpm_fields.errors import shorten

    assert shorten(list(range(10))) == "[0, 1, 2, 3, 4, … (10 items)]"
    assert shorten([1.5, 2]) == "[1.5, 2]"
    assert len(shorten(10**100_000)) < 60
    assert shorten({"a": 1}) == "{'a': 1}"


# --- #8 row 13: evaluate()'s input ------------------------------------------------------------------


def test_evaluate_ragged_list_is_an_input_error():
    with pytest.raises(InputError, match=r"points: .*not an \(N, 2\) or \(N, 3\) array"):
        gpm_fields.evaluate(default_scene(), [[0.0, 0.0], [-1.0, 0.5, 0.2]])


def test_evaluate_big_endian_float32_gets_float32_roundoff():
    radius = 4.8
    # 1e-6·R outside the sphere: round-off for float32 (2e-6·R), an error for float64 (1e-9·R)
    point = np.array([[-radius, radius * (1 + 1e-6)]])
    for dtype in ("<f4", ">f4"):
        out = gpm_fields.evaluate(default_scene(), point.astype(dtype), fields=["arrival_time"])
        assert np.isfinite(out["arrival_time"]).all()
    with pytest.raises(InputError, match="outside the projectile"):
        gpm_fields.evaluate(default_scene(), point.astype(">f8"))
    big = gpm_fields.evaluate(default_scene(), np.array([[-1.0, 2.0], [-3.0, 0.5]], dtype=">f8"))
    little = gpm_fields.evaluate(default_scene(), np.array([[-1.0, 2.0], [-3.0, 0.5]]))
    for name in little:
        np.testing.assert_array_equal(big[name], little[name])


def test_evaluate_accepts_one_field_name_and_a_dict_scene():
    pts = np.array([[0.0, 0.0], [-9.6, 0.0]])
    out = gpm_fields.evaluate(default_scene().to_dict(), pts, fields="arrival_time")
    assert list(out) == ["arrival_time"]
    np.testing.assert_allclose(out["arrival_time"], [0.0, 1.0865], atol=1e-4)
    with pytest.raises(InputError, match="fields: 'arrival_times' unknown"):
        gpm_fields.evaluate(default_scene(), pts, fields="arrival_times")
    with pytest.raises(InputError, match="fields: 3 is not a field name"):
        gpm_fields.evaluate(default_scene(), pts, fields=3)
    with pytest.raises(InputError, match="scene: .* is a str"):
        gpm_fields.evaluate("reference", pts)


# --- #8 row 14: the user's environment is exit 2, naming the path ------------------------------------


def test_parent_is_a_file(tmp_path, capsys):
    write(tmp_path / "file", "x")
    assert main(["run", "-q", "-o", str(tmp_path / "file" / "out")]) == 2
    err = capsys.readouterr().err
    assert str(tmp_path / "file") in err and "Not a directory" in err and "internal error" not in err


@pytest.fixture
def read_only_folder(tmp_path):
    folder = tmp_path / "ro"
    folder.mkdir()
    if (
        subprocess.run(
            ["mount", "-t", "tmpfs", "-o", "ro,size=1m", "none", str(folder)], capture_output=True
        ).returncode
        != 0
    ):
        pytest.skip("cannot mount a read-only tmpfs here (needs root)")
    yield folder
    subprocess.run(["umount", str(folder)], check=True)


def test_read_only_file_system(read_only_folder, capsys):
    assert main(["run", "-q", "-o", str(read_only_folder / "out")]) == 2
    err = capsys.readouterr().err
    assert str(read_only_folder) in err and "Read-only file system" in err


def test_permission_denied(tmp_path):
    if os.geteuid() != 0 or not os.path.exists("/usr/bin/setpriv"):
        pytest.skip("needs root and setpriv to run as another user")
    folder = tmp_path / "locked"
    folder.mkdir(mode=0o755)
    tmp_path.chmod(0o755)
    probe = subprocess.run(
        [
            "/usr/bin/setpriv",
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            sys.executable,
            "-c",
            "import gpm_fields",
        ],
        capture_output=True,
    )
    if probe.returncode != 0:
        pytest.skip("the package cannot be imported as user nobody here")
    out = subprocess.run(
        [
            "/usr/bin/setpriv",
            "--reuid=65534",
            "--regid=65534",
            "--clear-groups",
            sys.executable,
            "-m",
            "gpm_fields.cli",
            "run",
            "-q",
            "reference",
            "-o",
            str(folder / "out"),
        ],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "HOME": str(folder)},
    )
    assert out.returncode == 2, out.stderr
    assert "Permission denied" in out.stderr and str(folder) in out.stderr


def test_os_errors_map_to_documented_codes(monkeypatch, capsys):
    import errno

    from gpm_fields.cli import scenes as scenes_command

    def failing(err):
        def cmd(args):
            raise OSError(err, os.strerror(err), "/some/where")

        return cmd

    for err, code in ((errno.EACCES, 2), (errno.EROFS, 2), (errno.ENOSPC, 1)):
        monkeypatch.setattr(scenes_command, "run", failing(err))
        assert main(["scenes"]) == code
        line = capsys.readouterr().err
        assert "/some/where" in line and "internal error" not in line and line.count("\n") == 1


# --- #12 item 4: reruns are up to date -------------------------------------------------------------


def test_the_same_command_twice_is_up_to_date(tmp_path, capsys, monkeypatch):
    scene = write(
        tmp_path / "s.toml", 'effects = ["arrival_time"]\n' + PAPER + "[mesh]\nsize = 0.8\n[output]\ntimes = 3\n"
    )
    target = tmp_path / "out"
    assert main(["run", "-q", str(scene), "-o", str(target)]) == 0
    before = {p.name: p.stat().st_mtime_ns for p in target.rglob("*")}
    import gpm_fields.pipeline.run as run_module

    monkeypatch.setattr(run_module, "derive", lambda *a: (_ for _ in ()).throw(AssertionError("recomputed")))
    capsys.readouterr()
    assert main(["run", "-q", str(scene), "-o", str(target)]) == 0
    assert "up to date" in capsys.readouterr().out
    assert {p.name: p.stat().st_mtime_ns for p in target.rglob("*")} == before
    # a different scene still needs --overwrite, with the hint
    write(scene, scene.read_text().replace("velocity = 6.7", "velocity = 6.0"))
    assert main(["run", "-q", str(scene), "-o", str(target)]) == 2
    err = capsys.readouterr().err
    assert "--overwrite" in err and "impact.velocity = 6.7 there, 6.0 here" in err


def test_another_version_or_a_changed_file_is_not_up_to_date(tmp_path):
    target = tmp_path / "out"
    scene = default_scene().updated(JIM_ONLY)
    run_scene(scene, target)
    assert run_scene(scene, target).up_to_date
    write(target / "jim.csv", "edited")
    with pytest.raises(InputError, match="jim.csv' is missing or changed"):
        run_scene(scene, target)
    run_scene(scene, target, overwrite=True)
    summary = json.loads((target / "summary.json").read_text())
    summary["versions"]["gpm_fields"] = "0.0.1"
    write(target / "summary.json", json.dumps(summary))
    with pytest.raises(InputError, match="made by gpm-fields 0.0.1"):
        run_scene(scene, target)


# --- #12 item 5: attenuation only where pressures are used ------------------------------------------


def test_tungsten_on_aluminium_runs_without_attenuation(tmp_path, capsys):
    scene = write(tmp_path / "w.toml", TUNGSTEN_ON_AL)
    assert main(["info", str(scene)]) == 0
    out = capsys.readouterr().out
    assert "tail pressure PL" in out and "needs model.attenuation" in out
    assert "model.attenuation = {a = <GPa>, b = <dimensionless>}" in out
    assert main(["run", "-q", str(scene), "-o", str(tmp_path / "out")]) == 0
    res = gpm_fields.load(tmp_path / "out")
    d = gpm_fields.derive(Scene.from_toml(scene))
    assert d.delta_p is None and d.u == pytest.approx(d.us_projectile)
    expect = gpm_fields.evaluate(Scene.from_toml(scene), res.mesh.points[:, :2], fields=["arrival_time", "stage"])
    np.testing.assert_allclose(res.static["arrival_time"], expect["arrival_time"], rtol=1e-5, atol=1e-6)
    np.testing.assert_array_equal(res.static["stage"], expect["stage"])


def test_jim_alone_and_given_speed_need_no_attenuation(tmp_path):
    base = Scene.from_toml(write(tmp_path / "w.toml", TUNGSTEN_ON_AL))
    run_scene(base.updated({"effects": ["jim"], "model.speed": "average"}), tmp_path / "jim")
    given = base.updated({"model.speed": "given", "model.speed_value": 6.0})
    out = gpm_fields.evaluate(given, [[-4.0, 0.0]], fields=["arrival_time"])
    assert out["arrival_time"][0] == pytest.approx(4.0 / 6.0)


@pytest.mark.parametrize(
    "changes, needs",
    [
        ({"effects": ["peak_pressure"]}, "the effect 'peak_pressure'"),
        ({"model.speed": "average"}, "model.speed = 'average'"),
    ],
)
def test_pressures_without_attenuation_fail_before_any_work(tmp_path, capsys, changes, needs):
    scene = Scene.from_toml(write(tmp_path / "w.toml", TUNGSTEN_ON_AL)).updated(changes)
    with pytest.raises(SceneError) as caught:
        run_scene(scene, tmp_path / "out")
    message = str(caught.value)
    assert needs in message and "model.attenuation = {a = <GPa>, b = <dimensionless>}" in message
    assert sorted(p.name for p in tmp_path.iterdir()) == ["w.toml"]


# --- #12 item 7 and 9: logs and speed labels -------------------------------------------------------


def test_progress_without_a_terminal_is_one_line_per_task(tmp_path, capsys):
    scene = write(
        tmp_path / "s.toml",
        'effects = ["arrival_time"]\n' + PAPER + '[mesh]\nsize = 0.8\n[output]\ntimes = 3\nformats = ["pvd"]\n',
    )
    assert main(["run", str(scene), "-o", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    lines = err.splitlines()
    assert "\r" not in err and "%" not in err
    assert any(line.startswith("meshing ") and line.endswith(" s") for line in lines), err
    assert any(line.startswith("writing pvd ") for line in lines)
    assert len(lines) == len(set(lines)) <= 4


def test_validate_and_info_say_which_speed_k_uses(capsys):
    assert main(["validate"]) == 0
    assert "Hugoniot speed U = USP" in capsys.readouterr().out
    assert main(["info"]) == 0
    assert "k = U/V0 − 1" in (out := capsys.readouterr().out) and "model.speed = 'average', Eq 20" in out


# --- #9 item 4: a Scene cannot change after validation ------------------------------------------------


def test_scene_is_read_only_and_updated_is_the_way_to_change_it():
    scene = default_scene()
    with pytest.raises(TypeError):
        scene.data["impact"]["velocity"] = 99
    with pytest.raises(TypeError):
        scene.raw["impact"]["velocity"] = 99
    with pytest.raises(AttributeError):
        scene.output.formats.append("vtk")
    with pytest.raises((TypeError, AttributeError)):
        scene.impact["velocity"] = 99
    assert scene.impact.velocity == 6.7 and scene.output.formats == ["pvd", "xdmf"]
    faster = scene.updated({"impact.velocity": 7.0})
    assert faster.impact.velocity == 7.0 and scene.impact.velocity == 6.7
    assert gpm_fields.derive(faster).v0 == 7.0
    nested = scene.updated({"impact": {"velocity": 7.0}, "mesh.size": 0.5})
    assert nested.impact.velocity == 7.0 and nested.mesh.size == 0.5
    with pytest.raises(SceneError, match=r"impact\.velocity = 990\.0"):
        scene.updated({"impact.velocity": 990.0})
    with pytest.raises(SceneError, match=r"unknown key impact\.speed"):
        scene.updated({"impact.speed": 1.0})
    plain = scene.to_dict()
    plain["impact"]["velocity"] = 1.0
    plain["output"]["formats"].append("x")
    assert scene.impact.velocity == 6.7 and scene.to_dict()["output"]["formats"] == ["pvd", "xdmf"]
    assert json.loads(json.dumps(scene.to_dict())) == scene.to_dict()


def test_a_read_only_scene_still_pickles_and_copies():
    import copy
    import pickle

    scene = default_scene().updated({"output.times": [0.1, 0.2]})
    for clone in (pickle.loads(pickle.dumps(scene)), copy.deepcopy(scene), copy.copy(scene)):
        assert clone.to_dict() == scene.to_dict()
        with pytest.raises(TypeError):
            clone.data["impact"]["velocity"] = 99
    assert pickle.loads(pickle.dumps(scene.output)).times == [0.1, 0.2]


def test_broken_pipe_and_closed_stdout(monkeypatch, capsys):
    from gpm_fields.cli import scenes as scenes_command

    def broken(args):
        raise BrokenPipeError(32, "Broken pipe")

    monkeypatch.setattr(scenes_command, "run", broken)
    assert main(["scenes"]) == 141
    assert capsys.readouterr().err == ""
    out = subprocess.run(
        [sys.executable, "-m", "gpm_fields.cli", "scenes"],
        capture_output=False,
        stderr=subprocess.PIPE,
        text=True,
        preexec_fn=lambda: os.close(1),
        timeout=60,
    )
    assert out.returncode == 0 and out.stderr == ""


def test_float16_points_get_a_float16_roundoff():
    point = np.array([[-4.8, 4.8]], dtype=np.float16)  # on the equator, as float16 rounds it
    out = gpm_fields.evaluate(default_scene(), point, fields="arrival_time")
    assert np.isfinite(out["arrival_time"]).all()


def _owner(folder, host, boot, pid):
    atomic._owner_file(folder).write_text(json.dumps({"host": host, "boot_id": boot, "pid": pid}), encoding="utf-8")


def test_leftovers_of_other_machines_are_kept_and_of_a_previous_boot_removed(tmp_path):
    host, boot = atomic._host_and_boot()
    dead, live = _dead_pid(), 1
    other = tmp_path / f".out.new-{dead}-0123abcd"  # dead pid, but another host (shared NFS folder)
    old_boot = tmp_path / f".out.new-{live}-4567abcd"  # pid 1 is alive, but this folder predates the boot
    mine = tmp_path / f".out.new-{dead}-89abcdef"  # this host and boot, pid gone
    for folder in (other, old_boot, mine):
        folder.mkdir()
    _owner(other, "another-node", boot, dead)
    _owner(old_boot, host, "an-earlier-boot" if boot else "", live)
    _owner(mine, host, boot, dead)
    write(tmp_path / f".out.new-{dead}-fedcba98.owner", "{}")  # an owner file whose folder is gone
    run_scene(default_scene().updated(JIM_ONLY), tmp_path / "out")
    left = sorted(p.name for p in tmp_path.iterdir())
    expect = [other.name, other.name + ".owner", "out"]
    if not boot:  # no boot id on this system: pid 1 lives, so its folder stays
        expect = sorted(expect + [old_boot.name, old_boot.name + ".owner"])
    assert left == expect


def test_a_terminal_that_cannot_show_unicode_is_not_an_error(tmp_path):
    out = run_cli("info", env={**os.environ, "PYTHONIOENCODING": "ascii"}, timeout=60)
    assert out.returncode == 0 and "\\u0394P" in out.stdout
    out = run_cli(
        "run",
        "-q",
        str(write(tmp_path / "s.toml", 'effects = ["jim"]\n' + PAPER)),
        "-o",
        os.fsdecode(os.fsencode(str(tmp_path)) + b"/bad\xff"),
        env={**os.environ, "PYTHONIOENCODING": "ascii"},
        timeout=60,
    )
    assert out.returncode == 0 and "internal error" not in out.stderr


def test_a_missing_package_is_named(monkeypatch, capsys):
    from gpm_fields.cli import scenes as scenes_command

    def needs_pyvista(args):
        raise ModuleNotFoundError("No module named 'pyvista'", name="pyvista")

    monkeypatch.setattr(scenes_command, "run", needs_pyvista)
    assert main(["scenes"]) == 1
    err = capsys.readouterr().err
    assert "'pyvista' is not installed" in err and "./setup.sh" in err and "internal error" not in err


@pytest.mark.parametrize("times", [3, 1000])  # summary.json of 4 and of 5 digits' size
def test_summary_lists_its_own_size_exactly(tmp_path, times):
    scene = default_scene().updated({**JIM_ONLY, "output.times": [0.001 * i for i in range(1, times + 1)]})
    run_scene(scene, tmp_path / "out")
    summary = json.loads((tmp_path / "out" / "summary.json").read_text())
    size = (tmp_path / "out" / "summary.json").stat().st_size
    assert summary["files"]["summary.json"] == size and len(str(size)) == (4 if times == 3 else 5), size
    assert run_scene(scene, tmp_path / "out").up_to_date


def test_overwrite_keeps_files_the_user_added_to_a_result(tmp_path, capsys):
    target = tmp_path / "out"
    run_scene(default_scene().updated(JIM_ONLY), target)
    write(target / "my_view.pvsm", "a ParaView state")
    before = tree(target)
    assert main(["run", "-q", "-o", str(target), "--overwrite"]) == 2
    err = capsys.readouterr().err
    assert "my_view.pvsm" in err and "would delete them" in err
    assert tree(target) == before


def test_calibrate_reads_only_bounded_regular_files(tmp_path, capsys):
    out = run_cli("calibrate", "attenuation", "/dev/zero", timeout=30)
    assert out.returncode == 2 and "not a regular file" in out.stderr
    bad = write(tmp_path / "bad.csv", "P0,PL\n1.0," + "x" * 100_000 + "\n")
    assert main(["calibrate", "attenuation", str(bad)]) == 2
    err = capsys.readouterr().err
    assert len(err) < 500 and "(100000 characters)" in err


# --- Ctrl-C while VTK's extension modules initialise ---------------------------------------------

_INTERRUPT_AT_IMPORT = """
import os, signal, sys

fired = []

def interrupt_at(event, args):  # SIGINT to this process when the module named below is imported
    if event == "import" and args[0] == os.environ["INTERRUPT_AT"] and not fired:
        fired.append(True)
        os.kill(os.getpid(), signal.SIGINT)

sys.addaudithook(interrupt_at)  # VTK's own finder would hide the import from a sys.meta_path hook
from gpm_fields.cli import entry
sys.argv = ["gpm-fields", *sys.argv[1:]]
entry()
"""


@pytest.mark.slow
@pytest.mark.parametrize(
    "module",
    # The first two are imported from the C code that initialises another VTK module: there an
    # interrupt became "ImportError: Failed to load vtkRenderingContextOpenGL2" (exit 1) or a
    # segmentation fault (then with pyvista's plotting layer; the frames' own VTK modules now).
    ["vtkmodules.vtkRenderingOpenGL2", "vtkmodules.vtkRenderingUI", "vtkmodules.vtkRenderingAnnotation"],
)
def test_ctrl_c_while_vtk_initialises_is_a_clean_interrupt(tmp_path, module):
    scene = write(tmp_path / "s.toml", 'effects = ["render"]\n' + PAPER + "[output]\ntimes = 3\n")
    done = subprocess.run(
        [sys.executable, "-c", _INTERRUPT_AT_IMPORT, "run", "-q", str(scene), "-o", str(tmp_path / "out")],
        capture_output=True,
        text=True,
        timeout=120,
        env={**os.environ, "INTERRUPT_AT": module},
    )
    assert done.returncode == 130, done.stderr
    assert "interrupted" in done.stderr and "Traceback" not in done.stderr and "Error" not in done.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]
