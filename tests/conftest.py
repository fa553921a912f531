import numpy as np
import pytest

from trussmp import build_step_graph, load_truss


@pytest.fixture(scope="session")
def paper():
    return load_truss("paper")


@pytest.fixture(scope="session")
def robot():
    """The default cellular biped (models/cellular_biped.yaml)."""
    from trussmp.robot import load_robot

    return load_robot("default")


@pytest.fixture(scope="session")
def paper_graph(paper):
    return build_step_graph(paper, 0.0, 1.41)


def assert_valid_route(graph, nodes, start, goal):
    """Every route is a chain of valid steps: no repeats, no blocked node."""
    assert nodes[0] == start and nodes[-1] == goal
    assert len(set(nodes)) == len(nodes), f"repeated node in {nodes}"
    idx = graph.truss.indices(nodes)
    assert np.all(graph.usable[idx]), f"unusable node in {nodes}"
    for a, b in zip(idx, idx[1:]):
        assert graph.has_step(int(a), int(b)), f"{nodes}: no step between indices {a} and {b}"


# ---- every plan made in the suite is checked from its files alone ---------------------------
# plan_motion is wrapped for the whole session; each found plan is written as a plan folder
# (a copy of its trajectory, so the test's own objects stay untouched) and checked by
# trussmp.verify.check_files at margin 0: the trajectory, the truss file and the URDF read
# with Pinocchio, nothing of the planner's scene. A test whose plan fails that check errors.
_FOUND_PLANS: list = []


def _recording(plan_motion):
    import functools

    @functools.wraps(plan_motion)
    def recorded(truss, *args, **kwargs):
        plan = plan_motion(truss, *args, **kwargs)
        from trussmp.motion.trajectory import Trajectory

        if plan.found and isinstance(plan.trajectory, Trajectory):  # not a test's stand-in refinement
            robot = kwargs.get("robot", args[2] if len(args) > 2 else None)
            _FOUND_PLANS.append((truss, robot, plan))
        return plan

    return recorded


def pytest_configure(config):
    import trussmp.motion as motion
    import trussmp.motion.refine as refine

    motion.plan_motion = refine.plan_motion = _recording(refine.plan_motion)


@pytest.fixture(autouse=True)
def _plans_hold_from_their_files(tmp_path_factory):
    _FOUND_PLANS.clear()
    yield
    if not _FOUND_PLANS:
        return
    import copy

    from trussmp.planfolder import save_plan
    from trussmp.robot import Robot, load_robot
    from trussmp.verify import check_files

    plans, bad = list(_FOUND_PLANS), []
    _FOUND_PLANS.clear()
    for i, (truss, robot, plan) in enumerate(plans):
        robot = robot if isinstance(robot, Robot) else load_robot(robot or "default")
        folder = tmp_path_factory.mktemp("plan_files") / f"plan{i}"
        save_plan(copy.deepcopy(plan.trajectory), folder, truss, robot)
        failures = check_files(folder, margin=0.0)
        if failures:
            bad.append(f"plan {i} ({' -> '.join(map(str, plan.trajectory.route))}): {failures[0]}")
    assert not bad, "plans not collision-free from their own files: " + "; ".join(bad)


class FakeClock:
    """A ``perf_counter`` that advances ``tick`` seconds per call: a time limit fires after a count of checks."""

    def __init__(self, tick: float) -> None:
        self.tick = tick
        self.now = 0.0
        self.calls = 0

    def perf_counter(self) -> float:
        self.calls += 1
        self.now += self.tick
        return self.now


@pytest.fixture
def fake_clock(monkeypatch):
    """Route planners read this clock (1 ms per reading): their time limits fire the same way on any machine."""
    import types

    import trussmp.routing as routing
    import trussmp.routing.base as base

    clock = FakeClock(1e-3)
    fake = types.SimpleNamespace(perf_counter=clock.perf_counter)
    monkeypatch.setattr(base, "time", fake)
    monkeypatch.setattr(routing, "time", fake)
    return clock
