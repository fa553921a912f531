"""Insertion of one member into the structure: its path and the FCL test against what is in place.

A member's two connectors seat on their ball heads by a straight stroke of length
``stroke`` (m) ending at the seated pose:

* a member that brings a new ball head at its free end ``b`` slides along its own
  axis onto the ball head ``a`` it joins (the new ball head travels with it), so it
  sweeps the capsule from ``a`` to ``b + stroke * u`` (``u`` = unit vector a -> b), and
  the new ball head sweeps its own capsule from ``b`` to ``b + stroke * u``;
* a member between two ball heads already in place cannot come in along its axis (a
  ball head is in the way); it comes in sideways, along ``w``, the direction from
  the robot's stand node to the member, made perpendicular to the axis: it sweeps
  the slab between its retracted pose (``- stroke * w``) and its seated pose.

The swept volume is tested with FCL against every installed strut (a cylinder between
its ball-head surfaces), every ball head in place and the truss's obstacles. The part
of the member within ``end_clear`` of a ball head it seats on is the connector: it may
touch that ball head and the strut ends there, nothing else. The slab is represented
exactly as the union of a box (the flat part) and four capsules (its rounded edges).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import rot_z_to

#: default insertion stroke (m): how far before its seat a member starts its final straight approach
STROKE_M = 0.2
#: default connector length beyond a ball head's surface (m): the part of a member that may touch
#: its own ball heads and the strut ends there
CONNECTOR_M = 0.03


@dataclass(frozen=True)
class Sweep:
    """The swept volume of one insertion as FCL objects, and where it is."""

    objects: tuple
    kind: str  # "axial" or "lateral"
    direction: tuple[float, float, float]


def _capsule(p: np.ndarray, q: np.ndarray, r: float):
    import fcl

    d = q - p
    n = float(np.linalg.norm(d))
    if n < 1e-12:
        return fcl.CollisionObject(fcl.Sphere(r), fcl.Transform(p))
    return fcl.CollisionObject(fcl.Capsule(r, n), fcl.Transform(rot_z_to(d), (p + q) / 2))


def lateral_direction(a: np.ndarray, b: np.ndarray, stand: np.ndarray) -> np.ndarray:
    """Unit vector perpendicular to a-b, from the stand node towards the member (any perpendicular if degenerate)."""
    u = (b - a) / np.linalg.norm(b - a)
    w = (a + b) / 2 - stand
    w = w - (w @ u) * u
    n = float(np.linalg.norm(w))
    if n < 1e-9:
        w = rot_z_to(u)[:, 0]
        n = 1.0
    return w / n


def lateral_candidates(a: np.ndarray, b: np.ndarray, stand: np.ndarray, n: int = 12) -> list[np.ndarray]:
    """Sideways insertion directions to try, the one from the stand node first, then by angle from it
    (only those within 90 deg of it: the robot pushes the member away from itself)."""
    u = (b - a) / np.linalg.norm(b - a)
    w0 = lateral_direction(a, b, stand)
    v0 = np.cross(u, w0)
    out = []
    for k in sorted(range(n), key=lambda k: (min(k, n - k), k)):
        ang = 2 * np.pi * k / n
        if np.cos(ang) > 1e-9:
            out.append(np.cos(ang) * w0 + np.sin(ang) * v0)
    return out


def member_sweep(a: np.ndarray, b: np.ndarray, radius: float, node_radius: float, new_end: bool,
                 stand: np.ndarray, stroke: float = STROKE_M, connector: float = CONNECTOR_M,
                 direction: np.ndarray | None = None) -> Sweep:
    """FCL objects covering the insertion of the member a -> b (``new_end``: b arrives with it);
    ``direction``: the sideways insertion direction (default: from the stand node)."""
    import fcl

    a, b, stand = (np.asarray(v, dtype=float) for v in (a, b, stand))
    L = float(np.linalg.norm(b - a))
    u = (b - a) / L
    e = min(node_radius + connector, 0.45 * L)  # connector part at a seated end
    if new_end:
        body = _capsule(a + e * u, b + stroke * u, radius)
        ball = _capsule(b, b + stroke * u, node_radius)
        return Sweep((body, ball), "axial", tuple(u.tolist()))
    w = lateral_direction(a, b, stand) if direction is None else np.asarray(direction, dtype=float)
    p0, p1 = a + e * u, b - e * u
    sec = float(np.linalg.norm(p1 - p0))
    v = np.cross(u, w)
    R = np.column_stack([u, w, v])
    mid = (p0 + p1) / 2 - 0.5 * stroke * w
    slab = fcl.CollisionObject(fcl.Box(sec, stroke, 2 * radius), fcl.Transform(R, mid))
    caps = (_capsule(p0, p1, radius), _capsule(p0 - stroke * w, p1 - stroke * w, radius),
            _capsule(p0 - stroke * w, p0, radius), _capsule(p1 - stroke * w, p1, radius))
    return Sweep((slab, *caps), "lateral", tuple(w.tolist()))


class InstalledScene:
    """Struts and ball heads in place plus the truss's obstacles, as FCL objects, growing as members go in."""

    def __init__(self, node_xyz: dict[int, np.ndarray], node_radius: float, strut_radius: float,
                 obstacles: tuple = ()) -> None:
        self.xyz = node_xyz
        self.node_radius, self.strut_radius = float(node_radius), float(strut_radius)
        self.struts: dict[tuple[int, int], tuple[object, float]] = {}
        self.balls: dict[int, object] = {}
        self.obstacles = [(ob.name, ob.fcl_object()) for ob in obstacles]

    def add_node(self, n: int) -> None:
        import fcl

        if n not in self.balls:
            self.balls[n] = fcl.CollisionObject(fcl.Sphere(self.node_radius), fcl.Transform(self.xyz[n]))

    def add_strut(self, a: int, b: int, radius: float | None = None) -> None:
        r = self.strut_radius if radius is None else float(radius)
        pa, pb = self.xyz[a], self.xyz[b]
        u = (pb - pa) / np.linalg.norm(pb - pa)
        self.struts[(min(a, b), max(a, b))] = (_capsule_cyl(pa + self.node_radius * u, pb - self.node_radius * u, r),
                                               r)

    def first_hit(self, sweep: Sweep, ends: tuple[int, int], new_end: bool) -> str | None:
        """Name of the first thing in place the sweep meets (struts, then ball heads, then obstacles), or None.

        The ball heads ``ends`` and the struts at them are the connectors' business only near the
        ends: the sweep starts ``end_clear`` away from them, so meeting them is a true collision
        only further out (a strut crossing the member's path), which is what the test finds.
        """
        import fcl

        a, b = ends
        for (p, q), (obj, _) in sorted(self.struts.items()):
            for s in sweep.objects:
                if fcl.collide(s, obj):
                    return f"strut {p}-{q}"
        for n, obj in sorted(self.balls.items()):
            if n == a or (n == b and not new_end):
                continue
            for s in sweep.objects:
                if fcl.collide(s, obj):
                    return f"ball head {n}"
        for name, obj in self.obstacles:
            for s in sweep.objects:
                if fcl.collide(s, obj):
                    return f"obstacle {name}"
        return None


def _capsule_cyl(p: np.ndarray, q: np.ndarray, r: float):
    import fcl

    d = q - p
    return fcl.CollisionObject(fcl.Cylinder(r, float(np.linalg.norm(d))), fcl.Transform(rot_z_to(d), (p + q) / 2))
