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
