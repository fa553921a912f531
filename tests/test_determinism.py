"""Same inputs and seed -> the same plan bytes, whether the CPUs are idle or busy.

Each scene is planned by the CLI in a fresh process twice: once as it is, once while
every CPU is kept busy by spinning processes. Swing budgets count validity checks, so
the trajectory files must match byte for byte (trajectory.json without its timing
fields) and the removed steps must be the same.
"""

from __future__ import annotations

import contextlib
import json
import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
#: fields of trajectory.json that time the planner rather than describe the plan
TIMING_FIELDS = {"plan_time_s"}


@contextlib.contextmanager
def busy_cpus() -> Iterator[None]:
    """Keep every CPU busy with spinning child processes while the block runs."""
    spin = [subprocess.Popen([sys.executable, "-c", "while True: pass"]) for _ in range(os.cpu_count() or 2)]
    try:
        yield
    finally:
        for p in spin:
            p.kill()
        for p in spin:
            p.wait()


def plan(out: Path, *args: str) -> dict:
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-m", "trussmp", "plan", "--truss", "paper", "--no-verify", "--json",
                           "--out", str(out), *args], capture_output=True, text=True, env=env, cwd=out.parent)
    assert proc.returncode == 0, proc.stderr[-2000:]
    return json.loads(proc.stdout)


def without_timing(obj):
    if isinstance(obj, dict):
        return {k: without_timing(v) for k, v in obj.items() if k not in TIMING_FIELDS}
    if isinstance(obj, list):
        return [without_timing(v) for v in obj]
    return obj


def quiet_and_busy(tmp_path: Path, *args: str) -> tuple[tuple[dict, Path], tuple[dict, Path]]:
    (tmp_path / "quiet").mkdir()
    (tmp_path / "busy").mkdir()
    quiet = plan(tmp_path / "quiet" / "plan", *args)
    with busy_cpus():
        busy = plan(tmp_path / "busy" / "plan", *args)
    return (quiet, tmp_path / "quiet" / "plan"), (busy, tmp_path / "busy" / "plan")


def assert_same_files(a: Path, b: Path) -> None:
    assert (a / "trajectory.csv").read_bytes() == (b / "trajectory.csv").read_bytes()
    ja = json.loads((a / "trajectory.json").read_text())
    jb = json.loads((b / "trajectory.json").read_text())
    assert without_timing(ja) == without_timing(jb)
    # the timing fields were there to drop, and nothing else differs in the text either
    assert all("plan_time_s" in s for s in ja["swings"])
    assert json.dumps(without_timing(ja)) == json.dumps(without_timing(jb))


def test_paper_plan_with_ompl_swings_same_bytes_on_busy_cpus(tmp_path):
    (q, qdir), (b, bdir) = quiet_and_busy(tmp_path, "--start", "9", "--goal", "21", "--seed", "3")
    assert q["status"] == b["status"] == "FOUND"
    assert "RRTConnect" in {s["method"] for s in q["swings"]}  # the scene needs OMPL
    assert_same_files(qdir, bdir)


def test_fusion_aco_seed_5_same_route_and_removed_steps(tmp_path):
    """The reported case: 5 runs once gave 3 outcomes; failing swings exhaust their budget here."""
    (q, qdir), (b, bdir) = quiet_and_busy(tmp_path, "--start", "9", "--goal", "21", "--planner", "fusion-aco",
                                          "--seed", "5")
    assert q["status"] == b["status"] == "FOUND"
    assert q["failures"], "the case exercises replanning around failed swings"
    assert (q["route"], q["failures"], q["routes_tried"]) == (b["route"], b["failures"], b["routes_tried"])
    assert_same_files(qdir, bdir)


@pytest.mark.parametrize("seed", [5])
def test_fusion_aco_route_repeats_in_process(paper, seed):
    """The route planner alone repeats for a seed (its budget is iterations, never seconds)."""
    from trussmp import build_step_graph, plan_route

    g = build_step_graph(paper, 0.0, 1.41)
    a = plan_route(g, 9, 21, "fusion-aco", rng=seed)
    b = plan_route(g, 9, 21, "fusion-aco", rng=seed)
    assert a.nodes == b.nodes and a.history == b.history
    assert a.extra["time_limit_reached"] is False


@pytest.mark.parametrize("planner", ["aco", "gsa", "fusion-aco"])
def test_colony_time_limit_is_a_safety_stop_that_says_it_fired(planner, fake_clock):
    from trussmp import build_step_graph, plan_route, triangular_prism

    t = triangular_prism(12, 12, 4)
    g = build_step_graph(t, 0.0, 1.41)
    r = plan_route(g, 1, t.n_nodes, planner, rng=0, time_limit=1e-6)
    assert r.extra["time_limit_reached"] is True and r.message.startswith("time limit")
