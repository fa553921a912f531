"""Plan folders: self-contained, movable, written whole or not at all."""

from __future__ import annotations

import csv
import errno
import json
import os
import re
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import trussmp as tm
from trussmp.cli import main
from trussmp.errors import OutputError
from trussmp.files import AtomicDirectory, staging_leftovers
from trussmp.motion import load_trajectory, plan_motion
from trussmp.planfolder import same_truss, save_plan

REPO = Path(__file__).resolve().parents[1]
PLAN_FILES = {"trajectory.json", "trajectory.csv", "truss.json", "cellular_biped.yaml", "cellular_biped.urdf"}
STAGING = re.compile(r"^\.plan\.(tmp|old)-\d+-")


@pytest.fixture(scope="module")
def plan(paper, robot):
    mp = plan_motion(paper, 9, 21, robot, rng=1)
    assert mp.found, mp.message
    return mp


def _cli(capsys, *argv: str) -> tuple[int, str, str]:
    try:
        code = main(list(argv))
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    out, err = capsys.readouterr()
    return code, out, err


def check_complete(folder: Path) -> None:
    """``folder`` holds a whole plan set: every file, parseable, the CSV equal to the JSON."""
    assert {p.name for p in folder.iterdir()} == PLAN_FILES
    d = json.loads((folder / "trajectory.json").read_text(encoding="utf-8"))
    assert (d["truss"], d["robot"], d["robot_urdf"]) == ("truss.json", "cellular_biped.yaml", "cellular_biped.urdf")
    traj = load_trajectory(folder / "trajectory.json")
    with open(folder / "trajectory.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == ["t", *traj.joint_names, "stance", "stance_node"]
    assert len(rows) - 1 == len(traj)
    t = np.array([float(r[0]) for r in rows[1:]])
    q = np.array([[float(v) for v in r[1:1 + len(traj.joint_names)]] for r in rows[1:]])
    assert np.allclose(t, traj.t, atol=1e-6) and np.allclose(q, traj.q, atol=1e-8)
    assert [r[-2] for r in rows[1:]] == traj.stance
    assert same_truss(tm.load_truss(folder / "truss.json"), tm.load_truss("paper"))
    robot = tm.load_robot(folder / "cellular_biped.yaml")
    assert robot.urdf == (folder / "cellular_biped.urdf").read_text(encoding="utf-8")
    assert robot.urdf_path is not None and robot.urdf_path.parent == folder


# ---- self-contained, movable ------------------------------------------------------------------
def test_copied_folder_reopens_from_any_cwd(plan, paper, robot, tmp_path, monkeypatch, capsys):
    (tmp_path / "a").mkdir()
    first = save_plan(plan, tmp_path / "a" / "plan", paper, robot)
    assert first.trajectory == tmp_path / "a" / "plan" / "trajectory.json"
    check_complete(first.path)
    moved = tmp_path / "b" / "plan"
    shutil.copytree(first.path, moved)
    shutil.rmtree(tmp_path / "a")
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    monkeypatch.chdir(elsewhere)
    check_complete(moved)
    code, _, err = _cli(capsys, "view", str(moved / "trajectory.json"), "--html", "v.html")
    assert code == 0, err
    assert "animation" in (elsewhere / "v.html").read_text(encoding="utf-8").lower()
    code, _, err = _cli(capsys, "plot", "joints", str(moved / "trajectory.json"), "-o", "j.png")
    assert code == 0, err
    assert (elsewhere / "j.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # the independent check, on the files the moved folder names
    traj = load_trajectory(moved / "trajectory.json")
    assert traj.truss_path.parent == moved.resolve() and traj.robot_path.parent == moved.resolve()
    check = tm.check_trajectory(traj, tm.load_truss(traj.truss_path), tm.load_robot(traj.robot_path))
    assert check.ok, check.summary()
    # a relative path to the trajectory works too
    monkeypatch.chdir(tmp_path / "b")
    code, _, err = _cli(capsys, "view", "plan/trajectory.json", "--html", str(elsewhere / "w.html"))
    assert code == 0, err


def test_command_line_truss_and_robot_override_the_folder(plan, paper, robot, tmp_path, capsys):
    folder = save_plan(plan, tmp_path / "plan", paper, robot).path
    (folder / "truss.json").unlink()
    (folder / "cellular_biped.yaml").unlink()
    code, _, err = _cli(capsys, "view", str(folder / "trajectory.json"), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "truss" in err and err.count("\n") == 1
    assert not (tmp_path / "x.html").exists()
    code, _, err = _cli(capsys, "view", str(folder / "trajectory.json"), "--truss", "paper", "--html",
                        str(tmp_path / "x.html"))
    assert code == 2 and "robot" in err and "--robot" in err, err
    code, _, err = _cli(capsys, "view", str(folder / "trajectory.json"), "--truss", "paper", "--robot", "default",
                        "--html", str(tmp_path / "x.html"))
    assert code == 0, err
    assert (tmp_path / "x.html").is_file()
    # an override wins over a file that is present: a truss lacking the trajectory's nodes is refused
    save_plan(plan, tmp_path / "full", paper, robot)
    small = tm.triangular_prism(1, 1, 1)
    tm.save_truss(small, tmp_path / "small.json")
    code, _, err = _cli(capsys, "view", str(tmp_path / "full" / "trajectory.json"), "--truss",
                        str(tmp_path / "small.json"), "--html", str(tmp_path / "y.html"))
    assert code == 2 and "is not a node of truss" in err, err
    code, _, err = _cli(capsys, "plot", "joints", str(folder / "trajectory.json"), "-o", str(tmp_path / "j.png"))
    assert code == 0, err


def test_truss_with_obstacles_and_meshes_round_trips(plan, paper, robot, tmp_path):
    import trimesh

    mesh_src = tmp_path / "src" / "rock.stl"
    mesh_src.parent.mkdir()
    trimesh.creation.icosphere(subdivisions=1, radius=0.1).apply_translation([5.0, 5.0, 5.0]).export(mesh_src)
    d = tm.truss_to_dict(paper)
    d["obstacles"] = [{"name": "rock", "type": "mesh", "file": str(mesh_src), "units": "m"},
                      {"name": "crate", "type": "box", "center": [5000, 0, 0], "size": [300, 200, 100],
                       "rpy_deg": [10, 20, 30]}]
    d["blocked_nodes"] = [1]
    src_truss = tm.truss_from_dict(d, tmp_path / "src" / "t.json")
    built = tm.MeshObstacle("built", "", np.array([[6.0, 6, 6], [6.1, 6, 6], [6, 6.1, 6], [6, 6, 6.1]]),
                            np.array([[0, 1, 2], [0, 1, 3], [0, 2, 3], [1, 2, 3]]))
    truss = src_truss.with_obstacles([built])
    folder = save_plan(plan, tmp_path / "plan", truss, robot)
    assert sorted(p.name for p in folder.meshes) == ["built.obj", "rock.stl"]
    shutil.rmtree(tmp_path / "src")
    moved = tmp_path / "moved"
    shutil.move(folder.path, moved)
    back = tm.load_truss(moved / "truss.json")
    assert same_truss(back, truss) and not same_truss(back, paper)
    assert [o.name for o in back.obstacles] == ["rock", "crate", "built"]
    assert all(o.path.is_relative_to(moved.resolve()) for o in back.obstacles if isinstance(o, tm.MeshObstacle))


# ---- all or nothing -----------------------------------------------------------------------
def test_previous_folder_replaced_whole_or_kept(plan, paper, robot, tmp_path, monkeypatch):
    target = tmp_path / "plan"
    save_plan(plan, target, paper, robot)
    (target / "preview.html").write_text("stale", encoding="utf-8")
    before = {p.name: p.read_bytes() for p in target.iterdir()}
    import trussmp.planfolder as pf

    def full_disk(*_a, **_k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(pf.shutil, "copyfile", full_disk)
    with pytest.raises(OutputError, match="No space left"):
        save_plan(plan, target, paper, robot)
    assert {p.name: p.read_bytes() for p in target.iterdir()} == before
    assert [p.name for p in tmp_path.iterdir()] == ["plan"]
    monkeypatch.undo()
    save_plan(plan, target, paper, robot)  # the stale preview goes with the previous set
    check_complete(target)
    assert [p.name for p in tmp_path.iterdir()] == ["plan"]


def test_atomic_directory_without_exchange(tmp_path, monkeypatch):
    import trussmp.files as files

    monkeypatch.setattr(files, "_rename_exchange", lambda a, b: False)
    target = tmp_path / "out"
    for k in range(2):
        with AtomicDirectory(target) as tmp:
            (tmp / "f").write_text(str(k))
        assert (target / "f").read_text() == str(k)
    assert [p.name for p in tmp_path.iterdir()] == ["out"]
    with pytest.raises(RuntimeError), AtomicDirectory(target) as tmp:
        (tmp / "f").write_text("half")
        raise RuntimeError("stop")
    assert (target / "f").read_text() == "1" and [p.name for p in tmp_path.iterdir()] == ["out"]


def test_leftovers_of_dead_writers_are_recognised_and_cleaned(tmp_path):
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    dead = p.pid
    target = tmp_path / "out"
    stale = [tmp_path / f".out.tmp-{dead}-abc", tmp_path / f".out.old-{dead}-def"]
    live = tmp_path / f".out.tmp-{os.getpid()}-xyz"  # a writer still running: left alone
    for d in [*stale, live]:
        d.mkdir()
    assert staging_leftovers(target) == sorted(stale)
    with AtomicDirectory(target) as tmp:
        (tmp / "f").write_text("x")
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["out", live.name])


@pytest.mark.parametrize("argv, needle", [
    (["--out", "{tmp}/missing/plan"], "does not exist"),
    (["--out", "{tmp}/file"], "not a folder"),
    (["--out", "{tmp}/busy"], "not a plan folder"),
    (["--out", "{tmp}/plan", "--html", "{tmp}/missing/x.html"], "does not exist"),
    (["--out", "{tmp}/plan", "--html", "{tmp}/busy"], "is a folder"),
    (["--out", "{tmp}/plan", "--html", "{tmp}/plan/trajectory.json"], "file of the plan"),
])
def test_output_paths_checked_before_planning(argv, needle, tmp_path, capsys, monkeypatch):
    import trussmp.motion as motion

    def no_planning(*_a, **_k):
        raise AssertionError("planned before checking the output paths")

    monkeypatch.setattr(motion, "plan_motion", no_planning)
    (tmp_path / "file").write_text("x")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("keep")
    code, _, err = _cli(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "21",
                        *[a.replace("{tmp}", str(tmp_path)) for a in argv])
    assert code == 2 and needle in err and err.count("\n") == 1, err
    assert not (tmp_path / "plan").exists() and (tmp_path / "busy" / "notes.txt").read_text() == "keep"


def test_plan_html_inside_and_outside_the_folder(tmp_path, capsys):
    out = tmp_path / "plan"
    code, text, err = _cli(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "16", "--no-verify",
                           "--out", str(out), "--html", str(out / "preview.html"), "--json")
    assert code == 0, err
    assert {p.name for p in out.iterdir()} == PLAN_FILES | {"preview.html"}
    assert "preview.html" in json.loads(text)["files"]
    code, _, err = _cli(capsys, "plan", "--truss", "paper", "--start", "9", "--goal", "16", "--no-verify",
                        "--out", str(out), "--html", str(tmp_path / "side.html"))
    assert code == 0, err
    assert {p.name for p in out.iterdir()} == PLAN_FILES  # the folder was replaced whole
    assert "animation" in (tmp_path / "side.html").read_text(encoding="utf-8").lower()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["plan", "side.html"]


# ---- killed at every moment -----------------------------------------------------------------
def _start(out: Path) -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.Popen([sys.executable, "-m", "trussmp", "plan", "--truss", "paper", "--start", "9",
                             "--goal", "21", "--out", str(out)], cwd=out.parent, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # Ctrl-C reaches it


def _check_after_kill(out: Path) -> str:
    """The target is absent or complete; anything else beside it is a recognisable staging folder."""
    strays = [p.name for p in out.parent.iterdir() if p.name != out.name]
    assert all(STAGING.match(n) for n in strays), strays
    if not out.exists():
        return "absent"
    check_complete(out)
    return "complete"


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX signals")
def test_plan_killed_at_any_moment_leaves_no_partial_set(tmp_path):
    work = tmp_path / "work"
    work.mkdir()
    out = work / "plan"
    t0 = time.monotonic()
    p = _start(out)
    assert p.wait(timeout=300) == 0, p.stderr.read().decode()
    run_time = time.monotonic() - t0
    check_complete(out)
    reference = tmp_path / "reference"
    shutil.copytree(out, reference)
    outcomes: list[tuple[str, str, str]] = []
    delays = np.linspace(0.05, 0.95, 12) * run_time
    sigs = (signal.SIGTERM, signal.SIGKILL, signal.SIGINT)
    plan_kills = [("delay", float(d), sigs[k % 3]) for k, d in enumerate(delays)]
    # and at the moment the staging folder appears, and a little after (the write itself)
    plan_kills += [("staging", lag, sig) for lag, sig in ((0.0, signal.SIGKILL), (0.01, signal.SIGTERM),
                                                          (0.04, signal.SIGINT))]
    for k, (how, value, sig) in enumerate(plan_kills):
        if k % 3 == 0:  # some kills with no previous set, most replacing one
            shutil.rmtree(out, ignore_errors=True)
        elif not out.exists():
            shutil.copytree(reference, out)
        before = out.stat().st_ino if out.exists() else None
        p = _start(out)
        if how == "delay":
            time.sleep(value)
        else:
            deadline = time.monotonic() + 3 * run_time + 10  # safety stop only
            while p.poll() is None and time.monotonic() < deadline:
                if any(n.startswith(".plan.tmp-") for n in os.listdir(work)):
                    break
                time.sleep(0.002)
            time.sleep(value)
        finished = p.poll() is not None
        p.send_signal(sig)
        p.wait(timeout=60)
        p.stderr.close()
        state = _check_after_kill(out)
        if state == "complete":
            state = "previous set" if out.stat().st_ino == before else "new set"
        outcomes.append((how, "finished" if finished else sig.name, state))
    # the next run cleans what the killed ones left and writes a complete set
    p = _start(out)
    assert p.wait(timeout=300) == 0, p.stderr.read().decode()
    p.stderr.close()
    check_complete(out)
    assert [n.name for n in work.iterdir()] == ["plan"]
    print("kill outcomes:", outcomes)
    killed = [o for o in outcomes if o[1] != "finished"]
    assert len(killed) >= 8, outcomes  # most runs were really interrupted (the rest finished first)
