"""Start poses between dense struts, and docks the holder could not let go of."""

from __future__ import annotations

import numpy as np
import pytest

from trussmp import models_dir, octet_lattice
from trussmp.collision import Scene, Stance
from trussmp.motion import RefineOptions, check_trajectory, refine_route
from trussmp.motion.grips import grip_pose, start_candidates
from trussmp.motion.release import can_retreat
from trussmp.motion.stow import first_free_stow
from trussmp.robot import load_robot


@pytest.fixture(scope="module")
def seven():
    return load_robot(models_dir() / "cellular_7dof.yaml")


def test_interior_octet_start_plans_from_the_approach(seven):
    """Node 62 of octet_lattice(3, 3, 2) has 12 struts: no folded start pose is free for the best start
    approach, so the first swing starts backed off its first grip instead, and the plan checks out."""
    truss = octet_lattice(3, 3, 2)
    scene = Scene(truss, seven, 0.005)
    base = grip_pose(truss, 62, start_candidates(truss, 62)[0])
    assert first_free_stow(seven, lambda q: scene.is_valid(q, Stance("A", 62, base, {"B": set()}))) is None
    traj, fail = refine_route(truss, [62, 58], seven, scene, RefineOptions(), rng=1)
    assert fail is None and traj is not None
    assert traj.swings[0]["method"] == "start at the approach"
    assert check_trajectory(traj, truss, seven).ok
    again, _ = refine_route(truss, [62, 58], seven, scene, RefineOptions(), rng=1)  # same seed, same bytes
    assert again is not None and again.q.tobytes() == traj.q.tobytes() and again.t.tobytes() == traj.t.tobytes()
    # the fixed folded start alone (the old behaviour) cannot make this first swing
    folded, why = refine_route(truss, [62, 58], seven, scene, RefineOptions(stow=(0.0,) * 7), rng=1)
    assert folded is None and why is not None


def test_a_gripper_next_to_a_pitch_at_its_limit_cannot_back_off(robot):
    """Holding with B, gripper A docked at the origin along +z: with A's pitch at 40 deg it backs off 8 cm
    along its approach; with A's pitch at its 90 deg limit it cannot (and the failed query is remembered)."""
    def retreat(q_deg, failed):
        q = np.radians(np.array(q_deg, dtype=float))
        base_b = robot.dock_pose(q, "A", np.eye(4))
        a_dock = robot.dock_pose(q, "B", base_b)  # A's docking frame seen from B: the origin, z up
        assert np.allclose(a_dock[:3, 3], 0.0, atol=1e-9) and np.allclose(a_dock[:3, 2], [0, 0, 1], atol=1e-9)
        return can_retreat(robot, "B", base_b, q, a_dock[:3, 3], a_dock[:3, 2], 0.08, 0.6, 3,
                           np.random.default_rng(0), failed, True)

    failed: set[tuple] = set()
    assert retreat([0, 20, -40, 20, 0], failed) and not failed
    assert not retreat([0, 89.9, -100, 10, 0], failed) and len(failed) == 1


def test_plan_command_takes_the_step_precheck(tmp_path, capsys):
    """Mast goal 56 from 94: the biped docks on it when it lands with approaches from which the next step
    docks (the precheck's hints); without --precheck it gives up after 25 replans (seed 7)."""
    import json

    from trussmp.cli import main

    truss = tmp_path / "mast.json"
    assert main(["truss", "generate", "mast", "--param", "levels=25", "--param", "sides=4", "-o", str(truss)]) == 0
    capsys.readouterr()
    code = main(["plan", "--truss", str(truss), "--start", "94", "--goal", "56", "--precheck", "--seed", "7",
                 "--json", "--out", str(tmp_path / "p")])
    out = json.loads(capsys.readouterr().out)
    assert code == 0 and out["status"] == "FOUND" and out["route"][-1] == 56 and out["verified"]
