"""Rack slots: where the members of one depot wait, side by side, each clear of the truss.

A rack at ball head ``node`` holds its members parallel, centre out along :data:`RACK_SLOT_AXIS`: the
candidate places are the rack pose (the depot node's centre + the rack offset) + j x the slot spacing,
j = 0, +1, -1, +2, -2, ... (:func:`slot_offset`), :data:`ROW_PLACES` to a row; a rack of more members
than a row has clear places for stacks further rows along :data:`RACK_LAYER_AXIS`, one spacing apart,
centre out in the same way (row i = 0, +1, -1, ...: place k lies in row ``slot_offset(k // ROW_PLACES)``
at ``slot_offset(k % ROW_PLACES)``), so a large build's members wait within reach of the depot rather
than metres along one line. The members take the candidates in the order they are
picked, skipping any place where the racked tube would come closer to a strut or ball head than a
gripper's jaws need (:func:`slot_clear`): a rack beside the struts that leave the depot node would
otherwise put its outer members through them (the paper truss's node 6: places +-2 lie 28 mm from the
axes of struts 6-17 and 6-18, less than the two radii). The executor, the export's ``rack_slots`` and
the assembly planner's export (``rack_slots``) compute the places here; the executed mission records
each member's place (``lives.<member>.rack_pose`` of mission.json), which the check from the files reads.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..truss import Truss
from .member import Depot
from .stock import AssemblyInputError

#: a rack holds its members side by side, centre out: place j's centre is the rack pose's + j x the slot
#: spacing along this world direction (horizontal, across the racked member's axis, world x; -y: from a rack at
#: the paper truss's node 4 over the truss rather than away from it), j = 0, +1, -1, +2, -2, ... (:func:`slot_offset`)
RACK_SLOT_AXIS = (0.0, -1.0, 0.0)
#: places to a row of the rack (j = 0, +-1, ..., +-8: 1.04 m either side at the default 0.13 m spacing)
ROW_PLACES = 17
#: a rack's further rows stack along this world direction (across the racked member's axis and the rows')
RACK_LAYER_AXIS = (0.0, 0.0, 1.0)
#: candidate places tried per rack before the rack is refused (nine rows)
MAX_PLACES = 9 * ROW_PLACES


def slot_offset(k: int) -> int:
    """Rack place ``k``'s offset in spacings from the rack pose, centre out: 0, 1, -1, 2, -2, ..."""
    return (k + 1) // 2 if k % 2 else -(k // 2)


def rack_spacing(member_radius: float, jaw_radius: float, margin: float) -> float:
    """Centre to centre distance of two rack slots: a closing gripper's jaws (``jaw_radius``, the grab cell's)
    round a member fit between it and its neighbour, each with the collision margin to spare."""
    return 2.0 * (member_radius + jaw_radius + margin)


def _depot_pose(truss: Truss, node: int, offset: tuple[float, float, float], slot: int = 0,
                spacing: float = 0.0) -> np.ndarray:
    """The pose of rack place ``slot`` (its index in the centre-out order) of the rack at ``node``."""
    P = Depot(f"rack_{node}", node=node, offset=offset).member_pose(truss)
    row, place = divmod(slot, ROW_PLACES)
    P[:3, 3] += spacing * (slot_offset(place) * np.asarray(RACK_SLOT_AXIS, float)
                           + slot_offset(row) * np.asarray(RACK_LAYER_AXIS, float))
    return P


def _segment_distances(p: np.ndarray, q: np.ndarray, A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Shortest distances between segment p-q and each segment A[i]-B[i] (clamped closest points)."""
    d1, d2, r = q - p, B - A, p - A
    a, e, f = float(d1 @ d1), np.einsum("ij,ij->i", d2, d2), np.einsum("ij,ij->i", r, d2)
    c, b = r @ d1, d2 @ d1
    den = a * e - b * b
    with np.errstate(divide="ignore", invalid="ignore"):
        s = np.where(den > 1e-12, np.clip((b * f - c * e) / den, 0.0, 1.0), 0.0)
        # a point-like second segment: the point of p-q nearest it
        s = np.where(e <= 1e-12, np.clip(-c / a, 0.0, 1.0) if a > 1e-12 else 0.0, s)
        t = np.where(e > 1e-12, (b * s + f) / e, 0.0)
    # t outside [0, 1]: clamp it and recompute s for that end
    t2 = np.clip(t, 0.0, 1.0)
    s = np.where(t2 != t, np.clip((t2 * b - c) / a, 0.0, 1.0), s) if a > 1e-12 else s
    P = p + s[:, None] * d1
    Q = A + t2[:, None] * d2
    return np.linalg.norm(P - Q, axis=1)


def slot_clear(truss: Truss, pose: np.ndarray, half_length: float, spacing: float,
               planned: tuple[tuple[int, int], ...] = ()) -> bool:
    """Whether a member tube (axis along the pose's x, ``half_length`` either side of its centre) racked at
    ``pose`` leaves every strut and ball head of ``truss`` the room a neighbouring slot's member would:
    axis to axis at least half the spacing + the strut radius, axis to ball centre at least half the
    spacing + the ball radius (the spacing holds the member's radius: :func:`rack_spacing`). ``planned``:
    struts (node pairs) still to be installed, held to the same room."""
    c, x = pose[:3, 3], pose[:3, 0]
    p, q = c - half_length * x, c + half_length * x
    room = 0.5 * spacing
    have = set(truss.node_ids.tolist())  # a planned strut to a ball head not yet there: held to its ends known
    pairs = [(int(u), int(v)) for u, v in truss.struts.tolist()] + [
        (int(u), int(v)) for u, v in planned if u in have and v in have]
    if pairs:
        idx = np.array([[truss.index(u), truss.index(v)] for u, v in pairs])
        A, B = truss.xyz[idx[:, 0]], truss.xyz[idx[:, 1]]
        if float(_segment_distances(p, q, A, B).min()) < room + truss.strut_radius:
            return False
    u = np.clip(((truss.xyz - p) @ (q - p)) / max(float((q - p) @ (q - p)), 1e-12), 0.0, 1.0)
    near = np.linalg.norm(truss.xyz - (p + u[:, None] * (q - p)), axis=1)
    return bool(near.min() >= room + truss.node_radius)


def rack_layout(truss: Truss, node: int, offset: tuple[float, float, float], spacing: float,
                members: list[Any], planned: tuple[tuple[int, int], ...] = ()) -> list[tuple[int, np.ndarray]]:
    """(place index, pose) of each of ``members`` (in pick order) in the rack at ``node``: each takes the
    next candidate place whose tube is clear of the truss and of the ``planned`` struts (node pairs still to
    be installed: a member racked where one will go would block its seat) (:func:`slot_clear`). A rack with no clear
    place left within :data:`MAX_PLACES` raises AssemblyInputError naming the node and the member."""
    out: list[tuple[int, np.ndarray]] = []
    j = 0
    for m in members:
        while True:
            if j >= MAX_PLACES:
                raise AssemblyInputError(f"rack at node {node}: no place clear of the truss for member "
                                 f"{str(getattr(m, 'name', m))[:40]} within {MAX_PLACES} places")
            P = _depot_pose(truss, node, offset, j, spacing)
            j += 1
            if slot_clear(truss, P, m.body_half_length(), spacing, planned):
                out.append((j - 1, P))
                break
    return out


def rack_poses(lives: dict[str, Any], truss: Truss, offset: tuple[float, float, float], spacing: float
               ) -> dict[str, np.ndarray]:
    """Each member's pose in its rack: the members of one depot in their lives' order (the order they are
    picked), each in the next place clear of the truss and of the struts the lives install (:func:`rack_layout`)."""
    by_depot: dict[int, list[str]] = {}
    for name, lf in lives.items():
        by_depot.setdefault(int(lf.depot), []).append(name)
    planned = tuple(sorted({(min(lf.ends), max(lf.ends)) for lf in lives.values() if getattr(lf, "ends", None)}))
    out = {}
    for node, names in by_depot.items():
        for name, (_j, P) in zip(names, rack_layout(truss, node, offset, spacing, [lives[n].member for n in names],
                                                    planned)):
            out[name] = P
    return {n: out[n] for n in lives}


__all__ = ["MAX_PLACES", "RACK_LAYER_AXIS", "RACK_SLOT_AXIS", "ROW_PLACES", "rack_layout", "rack_poses", "rack_spacing",
           "slot_clear", "slot_offset"]
