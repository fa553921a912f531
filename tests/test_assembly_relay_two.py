"""A two-member relay exported by `trussmp assemble` executed at joint level by `trussmp mission`: the
paper truss without struts 17-24 and 23-24 (corner of the top layer at node 24), rack at node 6, robots on
nodes 2 and 5. One robot picks both members from two rack slots, hands each over, the other seats both
from the same stand; the plan is FOUND, its check from the files passes and the structure ends whole."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np

import trussmp as tm
from trussmp.truss import Truss, save_truss

PAPER = tm.load_truss("paper")
MISSING = {(17, 24), (23, 24)}


def _edges(t: Truss) -> set[tuple[int, int]]:
    return {(min(a, b), max(a, b)) for a, b in (map(int, e) for e in t.struts.tolist())}


def _cli(*args):
    return subprocess.run([sys.executable, "-W", "ignore", "-m", "trussmp", *args], capture_output=True, text=True)


def test_a_two_member_relay_exported_is_planned_and_checked_at_joint_level(tmp_path):
    keep = [e for e in PAPER.struts.tolist() if (min(e), max(e)) not in MISSING]
    start = Truss(PAPER.node_ids, PAPER.xyz, np.array(keep), node_radius=PAPER.node_radius,
                  strut_radius=PAPER.strut_radius, name="paper_less")
    save_truss(start, tmp_path / "start.json")
    out = tmp_path / "o"
    r = _cli("assemble", "--truss", str(tmp_path / "start.json"), "--target", "paper", "--depot", "6",
             "--robots", "2,5", "--out", str(out))
    assert r.returncode == 0, r.stderr
    plan = json.loads((out / "assembly.json").read_text())
    assert sorted(tuple(sorted(i["member"])) for i in plan["installs"]) == sorted(MISSING)
    assert len(plan["export"]["rack_slots"]) == 2  # both members racked side by side, one picker
    assert _edges(tm.load_truss(out / "truss_after.json")) == _edges(PAPER)

    m = _cli("mission", str(out / "mission.yaml"), "--out", str(tmp_path / "run"), "--json")
    assert m.returncode == 0, m.stdout[-400:] + m.stderr[-400:]
    doc = json.loads(m.stdout)
    assert doc["status"] == "FOUND", doc.get("message")
    installs = [e for e in doc["events"] if e["event"] == "install"]
    assert sorted(tuple(sorted(e["nodes"])) for e in installs) == sorted(MISSING)
    assert all(e["seat_error_mm"] < 1.0 for e in installs)
    assert sum(1 for e in doc["events"] if e["event"] == "handover") == 2

    from trussmp.mission.check import check_mission

    check = check_mission(tmp_path / "run")  # the independent check, from the written files
    assert check.ok, str(check)[:300]
    assert _edges(tm.load_truss(tmp_path / "run" / "truss_after.json")) == _edges(PAPER)
