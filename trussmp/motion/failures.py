"""Why a step of a route could not be refined: the reasons, the failure record, dead ends."""

from __future__ import annotations

from dataclasses import dataclass

from ..steps import StepGraph
from .grips import MIN_STRUT_ANGLE

IK_UNREACHABLE = "IK unreachable"
GRIP_BLOCKED = "grip blocked"
SWING_NOT_FOUND = "swing not found"
#: the target ball head has no approach clear of its struts and obstacles (a geometric dead end)
NO_FREE_APPROACH = "no free approach"
#: not a step's fault: no route from this start can be refined, so replanning stops
START_BLOCKED = "start grip blocked"
#: the wall-clock safety stop of a swing fired: the plan stops (no load-dependent replanning)
TIME_LIMIT = "time limit"
#: failure reasons learnt by step class (the others by their exact local context)
CLASS_REASONS = (IK_UNREACHABLE, GRIP_BLOCKED, SWING_NOT_FOUND)
#: of two failures at the same swing the refinement reports the more specific (higher) one
REASON_RANK = {IK_UNREACHABLE: 0, GRIP_BLOCKED: 1, SWING_NOT_FOUND: 2, NO_FREE_APPROACH: 3, START_BLOCKED: 4}


@dataclass(frozen=True)
class StepFailure:
    """Why the step ``holding -> target`` could not be refined."""

    holding: int
    target: int
    reason: str
    detail: str = ""

    def __str__(self) -> str:
        return f"step {self.holding} -> {self.target}: {self.reason}" + (f" ({self.detail})" if self.detail else "")


def boxed_in(node: int) -> str:
    return f"every direction is within {MIN_STRUT_ANGLE:g} deg of one of its struts or enters an obstacle"


def cut_off_nodes(graph: StepGraph, failures: list[StepFailure]) -> dict[int, list[str]]:
    """Nodes all of whose steps in ``graph`` failed, with the distinct reasons (geometric dead ends)."""
    failed: dict[int, dict[int, str]] = {}
    for f in failures:
        why = f.reason if not f.detail.startswith("out of reach") else "out of reach"
        failed.setdefault(f.holding, {})[f.target] = why
        failed.setdefault(f.target, {}).setdefault(f.holding, why)
    out: dict[int, list[str]] = {}
    for node, bad in failed.items():
        nbrs = {int(graph.truss.node_ids[j]) for j in graph.neighbors(graph.truss.index(node))}
        if nbrs and nbrs <= set(bad):
            out[node] = sorted(set(bad.values()))
    return out


def dead_ends(graph: StepGraph, failures: list[StepFailure]) -> str:
    cut = cut_off_nodes(graph, failures)
    if not cut:
        return ""
    return "every step at " + "; ".join(f"node {n} fails ({', '.join(r)})" for n, r in sorted(cut.items())) + ". "
