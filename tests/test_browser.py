"""The static HTML renders in headless Chromium and the robot moves between two animation times.

Skipped only when Chromium is absent and ``CI`` is unset; under CI a missing browser fails.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import trussmp as tm
from trussmp.viz.scene import offline_visualizer, save_html, scene_html

CHROMIUM_FLAGS = [
    "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader",
    "--no-first-run", "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--hide-scrollbars", "--window-size=800,600", "--virtual-time-budget=4000",
]


def find_chromium() -> str | None:
    for name in ("chromium", "chromium-browser", "google-chrome", "chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


@pytest.fixture(scope="module")
def chromium() -> str:
    path = find_chromium()
    if path is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is required under CI (apt-get install chromium)")
        pytest.skip("chromium not installed")
    return path


def screenshots(browser: str, pages: dict[str, Path], folder: Path) -> dict[str, np.ndarray]:
    """Render each HTML page (in parallel, fresh profiles) -> RGB arrays."""
    from PIL import Image

    procs = {}
    for name, html in pages.items():
        png = folder / f"{name}.png"
        cmd = [browser, *CHROMIUM_FLAGS, f"--user-data-dir={folder / ('profile-' + name)}",
               f"--screenshot={png}", html.resolve().as_uri()]
        procs[name] = (subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE), png)
    out = {}
    for name, (p, png) in procs.items():
        try:
            _, err = p.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            p.kill()
            p.communicate()
            pytest.fail(f"chromium timed out rendering {name}")
        assert png.is_file(), f"no screenshot of {name}: {err.decode(errors='replace')[-2000:]}"
        out[name] = np.asarray(Image.open(png).convert("RGB")).astype(np.int16)
    return out


def _differs(a: np.ndarray, b: np.ndarray, tol: int = 40) -> np.ndarray:
    return np.abs(a - b).sum(axis=2) > tol


def test_plan_html_renders_and_robot_moves(chromium, tmp_path):
    """The static HTML of the real 9 -> 21 plan, made by the project's own commands."""
    from trussmp.cli import main
    from trussmp.motion import load_trajectory

    assert main(["plan", "--truss", "paper", "--start", "9", "--goal", "21", "--out", str(tmp_path / "plan"),
                 "--no-verify"]) == 0
    traj = load_trajectory(tmp_path / "plan" / "trajectory.json")
    truss = tm.load_truss(traj.truss_path)
    route = list(traj.route)
    assert route == [9, 16, 18, 19, 21]
    # two times when the robot is in view: at rest on node 9, and mid-way through swing 2
    sw = traj.swings[1]
    t_a, t_b = 0.0, 0.5 * (sw["t_start"] + sw["t_end"])
    empty = offline_visualizer()
    (tmp_path / "empty.html").write_text(scene_html(empty), encoding="utf-8")
    pages = {
        "empty": tmp_path / "empty.html",
        "norobot": save_html(tmp_path / "norobot.html", truss, routes=route),
        "start": save_html(tmp_path / "start.html", truss, routes=route, trajectory=traj, paused_at=t_a),
        "end": save_html(tmp_path / "end.html", truss, routes=route, trajectory=traj, paused_at=t_b),
    }
    shots = screenshots(chromium, pages, tmp_path)
    npx = shots["empty"].shape[0] * shots["empty"].shape[1]
    # the truss and route rendered: clearly different from the empty viewer
    assert _differs(shots["norobot"], shots["empty"]).sum() > 0.01 * npx
    # the robot region: where either robot pose differs from the scene without robot
    robot_start = _differs(shots["start"], shots["norobot"])
    robot_end = _differs(shots["end"], shots["norobot"])
    region = robot_start | robot_end
    assert robot_start.sum() > 0.003 * npx and robot_end.sum() > 0.003 * npx, "robot not drawn"
    moved = _differs(shots["start"], shots["end"]) & region
    assert moved.sum() > 0.3 * region.sum(), f"robot barely moved: {moved.sum()} of {region.sum()} pixels"


# ---- missions and assemblies ---------------------------------------------------------------
TWO_AND_A_BOX = """format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: r1, robot: default, start: 9, holding: A, goal: 16}
  - {name: r2, robot: default, start: 21, holding: A, goal: 19}
obstacles:
  - name: sweeper
    type: box
    size: [0.3, 0.3, 0.3]
    keyframes:
      - {t: 0.0, center: [3.0, 0.0, 0.25]}
      - {t: 6.0, center: [3.0, 3.5, 0.25]}
"""


def _hue_mask(shot: np.ndarray, colour: int, tol: float = 10.0) -> np.ndarray:
    """Pixels whose hue is within ``tol`` degrees of ``colour``'s, saturated and not dark."""
    def hsv(rgb: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        rgb = rgb.astype(float) / 255.0
        mx, mn = rgb.max(axis=-1), rgb.min(axis=-1)
        c = np.where(mx - mn > 0, mx - mn, 1.0)
        r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
        h = np.where(mx == r, (g - b) / c % 6, np.where(mx == g, (b - r) / c + 2, (r - g) / c + 4)) * 60.0
        return h, np.where(mx > 0, (mx - mn) / np.where(mx > 0, mx, 1.0), 0.0), mx

    ref = np.array([(colour >> 16) & 255, (colour >> 8) & 255, colour & 255])
    h0 = float(hsv(ref[None, None])[0][0, 0])
    h, s, v = hsv(shot)
    dh = np.abs((h - h0 + 180.0) % 360.0 - 180.0)
    return (dh < tol) & (s > 0.45) & (v > 0.25)


def _centroid(mask: np.ndarray) -> np.ndarray:
    ys, xs = np.nonzero(mask)
    return np.array([xs.mean(), ys.mean()])


@pytest.fixture(scope="module")
def mission_folder(tmp_path_factory) -> Path:
    """Two robots with one-step routes on the paper truss and a keyframed box beside it (plans in ~2 s)."""
    d = tmp_path_factory.mktemp("mission")
    (d / "m.yaml").write_text(TWO_AND_A_BOX)
    plan = tm.plan_mission(d / "m.yaml")
    assert plan.found, plan.message
    plan.save(d / "out")
    return d / "out"


def test_mission_html_every_robot_in_its_colour_and_the_box_moves(chromium, mission_folder, tmp_path):
    """The mission preview: all robots, each in its own colour and moving, and the moving box animated."""
    from trussmp.cli import main
    from trussmp.mission.view import OBSTACLE_COLOR, robot_colour

    t_a, t_b = 0.5, 4.0
    for name, t in (("a", t_a), ("b", t_b)):
        assert main(["view", str(mission_folder), "--html", str(tmp_path / f"{name}.html"),
                     "--paused-at", str(t), "--fps", "10"]) == 0
    (tmp_path / "empty.html").write_text(scene_html(offline_visualizer()), encoding="utf-8")
    shots = screenshots(chromium, {n: tmp_path / f"{n}.html" for n in ("empty", "a", "b")}, tmp_path)
    npx = shots["empty"].shape[0] * shots["empty"].shape[1]
    assert _differs(shots["a"], shots["empty"]).sum() > 0.01 * npx
    for k in range(2):  # each robot: drawn in its own colour at both times, and elsewhere at the second
        ma, mb = (_hue_mask(shots[n], robot_colour(k)) for n in ("a", "b"))
        assert ma.sum() > 0.001 * npx and mb.sum() > 0.001 * npx, f"robot {k} not drawn in its colour"
        assert (ma ^ mb).sum() > 0.5 * max(ma.sum(), mb.sum()), f"robot {k} barely moved"
    ba, bb = (_hue_mask(shots[n], OBSTACLE_COLOR) for n in ("a", "b"))
    assert ba.sum() > 0.001 * npx and bb.sum() > 0.001 * npx, "moving box not drawn"
    assert np.linalg.norm(_centroid(ba) - _centroid(bb)) > 20, "moving box did not move"
    assert not _hue_mask(shots["empty"], OBSTACLE_COLOR).any()


@pytest.fixture(scope="module")
def sec5_folder(tmp_path_factory) -> Path:
    from trussmp.assembly.folder import write_sec5_folder
    from trussmp.assembly.sec5 import build_sec5

    return write_sec5_folder(build_sec5(), tmp_path_factory.mktemp("sec5") / "sec5")


def test_assembly_html_member_is_carried_and_seated(chromium, sec5_folder, tmp_path):
    """The Sec. 5 folder's preview: the member is drawn at 4, 10 and 12 s and moves between 4 s and 10 s."""
    from trussmp.assembly.view import MEMBER_COLOR
    from trussmp.cli import main

    for t in (4, 10, 12):
        assert main(["view", str(sec5_folder), "--html", str(tmp_path / f"t{t}.html"), "--paused-at", str(t),
                     "--fps", "10"]) == 0
    (tmp_path / "empty.html").write_text(scene_html(offline_visualizer()), encoding="utf-8")
    pages = {f"t{t}": tmp_path / f"t{t}.html" for t in (4, 10, 12)}
    shots = screenshots(chromium, {**pages, "empty": tmp_path / "empty.html"}, tmp_path)
    assert not _hue_mask(shots.pop("empty"), MEMBER_COLOR).any()
    masks = {n: _hue_mask(s, MEMBER_COLOR) for n, s in shots.items()}
    for n, m in masks.items():  # the tube is 3 cm thick: a few pixels wide at this camera, nothing else is yellow
        assert m.sum() > 30, f"member not drawn at {n}"
    assert np.linalg.norm(_centroid(masks["t4"]) - _centroid(masks["t10"])) > 30, "member did not move"
    assert (masks["t4"] & masks["t10"]).sum() < 0.2 * masks["t4"].sum()
