"""Validity of configurations and joint-space segments in one stance, batched.

Per stance, the static objects are cut down once to those within the robot's reach of
the holding dock (so a check costs the same on any truss size), and the allowed-contact
rules become a mask over (robot sphere, static object). Per query (or per batch of the
states of a segment) the broad phase is plain numpy: every robot shape is covered by
a few spheres along its axis, every static object by a capsule (struts; balls and
obstacles are points with a radius). Only the pairs whose bounding volumes come
within :data:`~trussmp.collision.table.BROAD_SLACK` of touching go to FCL's exact
``collide``, called directly with the pair's known identity (no callback, no manager).
The verdicts are those of the per-configuration reference scene.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from typing import TYPE_CHECKING

import fcl
import numpy as np

from ..errors import TrussmpError
from .kinematic import KinematicPass, robot_bodies
from .prefilter import CoalPrefilter
from .report import Contact, self_contact, static_contact
from .rules import SKIP, Stance
from .table import BROAD_SLACK

if TYPE_CHECKING:
    from .scene import Scene

#: candidate static rows up to which the one-call Pinocchio + coal pass is used (its cost grows with them:
#: about 10 us at 66 rows, 59 us at 419, where the numpy + FCL path takes 54 us)
KINEMATIC_MAX_STATIC = 256
#: states per batch of a segment check, growing (early exit on a blocked segment)
CHUNKS = (8, 32, 128)
_EMPTY3 = (np.zeros(0, np.intp),) * 3
_EMPTY2 = (np.zeros(0, np.intp),) * 2


def bisection_order(n: int) -> Sequence[int]:
    """0..n with the ends first, then midpoints of ever finer halvings."""
    order = [n, 0]
    seen = {0, n}
    step = n
    while step > 1:
        half = step // 2 if step % 2 == 0 else (step + 1) // 2
        for start in range(0, n, step):
            m = start + half
            if m < n and m not in seen:
                seen.add(m)
                order.append(m)
        step = half
    if len(order) < n + 1:
        order.extend(i for i in range(n + 1) if i not in seen)
    return order


#: checks a stance gets through the numpy + FCL path before its one-call pass is built
#: (building costs about as much as 50-100 checks; many stances see only a few)
KINEMATIC_AFTER = 32


#: one-call passes a scene keeps built at once (each holds a Pinocchio/coal model of the stance's
#: truss rows, several MB): the oldest is dropped, and rebuilt if its stance is checked again
KINEMATIC_KEEP = 48


class PassPool:
    """The built :class:`KinematicPass` objects of one scene, at most ``keep`` at a time (oldest dropped).

    Checkers of past stances stay referenced by swing records and planners; without a bound their
    passes made memory grow with every stance a long or many-robot plan visits. A dropped pass only
    costs a rebuild: both paths give the same verdicts.
    """

    def __init__(self, keep: int = KINEMATIC_KEEP) -> None:
        self.keep = int(keep)
        self._built: dict[int, _LazyPass] = {}

    def add(self, lazy: _LazyPass) -> None:
        while len(self._built) >= self.keep:
            self._built.pop(next(iter(self._built))).drop()
        self._built[id(lazy)] = lazy

    def __len__(self) -> int:
        return len(self._built)


class _LazyPass:
    """Builds a stance's :class:`KinematicPass` once it has been asked for ``KINEMATIC_AFTER`` checks.

    Shared by the checkers of equal stances, so it is built once for all of them; ``pool`` bounds
    how many are built at once across the scene.
    """

    def __init__(self, build: Callable[[], KinematicPass] | None, pool: PassPool | None = None) -> None:
        self.build = build
        self.pool = pool
        self.possible = build is not None
        self.left = KINEMATIC_AFTER
        self.made: KinematicPass | None = None

    def get(self, n: int) -> KinematicPass | None:
        """The pass, counting ``n`` more checks towards building it."""
        if self.made is None and self.build is not None:
            self.left -= n
            if self.left <= 0:
                self.made = self.build()
                if self.pool is not None:
                    self.pool.add(self)
        return self.made

    def drop(self) -> None:
        """Free the built pass; it is built again after ``KINEMATIC_AFTER`` more checks."""
        self.made = None
        self.left = KINEMATIC_AFTER


class StanceChecker:
    """``is_valid(q)``, ``is_motion_valid(q1, q2)`` and ``report(q)`` for one stance of a scene.

    Owns its own robot FCL objects, so checkers of different stances can be used in turn.
    Shapes whose pose does not depend on ``q`` in this stance (the holding gripper's
    body) are checked against the truss once, here, and left out of the per-query work.
    ``checks`` counts configurations judged (a segment counts the states it visited).
    """

    def __init__(self, scene: Scene, stance: Stance, resolution: float = 0.01) -> None:
        if not resolution > 0:
            raise TrussmpError(f"resolution: expected a positive angle, got {resolution!r}")
        proto = scene.prepared(stance)
        if proto is not None:  # the same stance seen before: share what was built for it
            self.__dict__.update(proto.__dict__)
            self.stance = stance
            self.resolution = float(resolution)
            self.checks = 0
            return
        self.scene = scene
        self.stance = stance
        self.resolution = float(resolution)
        self.checks = 0
        table, rt, place = scene.table, scene.robot_table, scene.placement
        self.rules = scene.contact_rules(stance)
        self._objs = rt.make_objects()
        self._shapes = rt.shapes
        self.fixed_shapes = place.fixed_shapes(stance)
        k = len(rt)
        moving = np.array([n for n in range(k) if n not in self.fixed_shapes], dtype=np.intp)
        self.moving_shapes = moving
        self._turn = [len(self._shapes[n].dims) > 1 or self._shapes[n].kind == "box" for n in range(k)]
        # static rows the robot can reach from the holding dock
        reach = place.reach(rt.sphere_shape, rt.sphere_z, rt.sphere_radius)
        cand = np.arange(len(table)) if reach is None else table.near(stance.base_pose[:3, 3], reach)
        self.candidates = cand
        # broad phase arrays: spheres of moving shapes vs candidate capsules
        sph = np.flatnonzero(np.isin(rt.sphere_shape, moving))
        self._sph = sph
        self._sph_shape = rt.sphere_shape[sph]
        self._sph_z = rt.sphere_z[sph]
        a, u = table.seg_a[cand], table.seg_u[cand]
        self._ut, self._at = np.ascontiguousarray(u.T), np.ascontiguousarray(a.T)
        self._au = np.einsum("ij,ij->i", a, u)
        self._len = table.seg_len[cand]
        reach2 = (rt.sphere_radius[sph][:, None] + table.radius[cand][None, :] + 2 * BROAD_SLACK) ** 2
        # |x - a - tc u|^2 - reach^2 = |x|^2 + (|a|^2 - reach^2) - 2 x.a - tc (2 t - tc), t = x.u - a.u
        k2 = np.einsum("ij,ij->i", a, a)[None, :] - reach2
        k2[self.rules.skipped(self._sph_shape, cand)] = np.inf
        self._k2 = k2
        # self pairs with at least one moving shape, as sphere pairs
        pairs = scene.self_pairs
        fixed = np.zeros(k, dtype=bool)
        fixed[list(self.fixed_shapes)] = True
        both = fixed[pairs[:, 0]] & fixed[pairs[:, 1]] if len(pairs) else np.zeros(0, dtype=bool)
        self._pairs = pairs[~both]
        # one enclosing sphere per shape (centred on its origin) for the self broad phase
        enclose = np.zeros(k)
        np.maximum.at(enclose, rt.sphere_shape, np.abs(rt.sphere_z) + rt.sphere_radius)
        self._pair_list: list[tuple[int, int]] = [(int(a), int(b)) for a, b in self._pairs.tolist()]
        self._self_i = np.ascontiguousarray(self._pairs[:, 0])
        self._self_j = np.ascontiguousarray(self._pairs[:, 1])
        self._self_reach2 = (enclose[self._self_i] + enclose[self._self_j] + 2 * BROAD_SLACK) ** 2
        # centre differences of all self pairs as one product: (+1 at i, -1 at j) @ centres
        diff = np.zeros((len(self._pairs), k))
        diff[np.arange(len(self._pairs)), self._self_i] = 1.0
        diff[np.arange(len(self._pairs)), self._self_j] -= 1.0
        self._self_diff = diff
        # coarse static stage: one enclosing sphere per moving shape
        reach1 = (enclose[moving][:, None] + table.radius[cand][None, :] + 2 * BROAD_SLACK) ** 2
        k1 = np.einsum("ij,ij->i", a, a)[None, :] - reach1
        skip1 = self.rules.skipped(moving, cand)
        k1[skip1] = np.inf
        self._k1 = k1
        self._plain = fcl.CollisionRequest()
        self._request = fcl.CollisionRequest(num_max_contacts=1, enable_contact=True)
        self._scratch = fcl.CollisionResult()
        # what the fixed shapes hit is the same for every q
        W0 = place.poses(np.zeros(place.n_joints or 0), stance) if self.fixed_shapes else None
        if W0 is not None:
            for n in self.fixed_shapes:
                self._set(n, W0[n])
        self._pre_args = (table, rt.shapes, scene.margin, self.rules, cand, moving, scene.end_zone)
        self._pre_made: CoalPrefilter | None = None
        fixed_pairs = pairs[both]
        self._fixed_contacts = self._fixed_static_contacts(cand) + [
            c for a, b in fixed_pairs.tolist() if (c := self._self_pair_contact(a, b, True)) is not None]
        self._lazy = _LazyPass(self._kinematic_pass(scene, stance, cand, moving), scene.passes)
        scene.remember(stance, self)

    @property
    def _pre(self) -> CoalPrefilter:
        """The coal prefilter of the numpy + FCL path, built on first use."""
        if self._pre_made is None:
            self._pre_made = CoalPrefilter(*self._pre_args)
        return self._pre_made

    def _kinematic_pass(self, scene: Scene, stance: Stance, cand: np.ndarray,
                        moving: np.ndarray) -> Callable[[], KinematicPass] | None:
        """What builds the one-call C++ pass of this stance, or None (no serial Pinocchio model, or too many rows)."""
        if not scene.fast_pass or len(cand) > KINEMATIC_MAX_STATIC:
            return None
        bodies = robot_bodies(scene.robot, self._shapes, scene.placement.apply_offset)
        model = getattr(scene.robot, "model", None)
        chain = scene.chain(stance.gripper) if bodies is not None and model is not None else None
        if chain is None or bodies is None:
            return None
        shapes, table, rules, pairs = self._shapes, scene.table, self.rules, self._pair_list
        margin, end_zone = scene.margin, scene.end_zone
        return lambda: KinematicPass(chain, bodies, shapes, table, rules, stance, cand, moving, pairs, margin, end_zone)

    @property
    def _fast(self) -> KinematicPass | None:
        """The stance's one-call pass if it was built."""
        return self._lazy.made

    def _static_ok(self, W: np.ndarray) -> bool:
        """Exact robot-vs-static verdict; the coal prefilter only serves stances without a one-call pass."""
        if self._lazy.possible:
            return self._static_valid(W)
        return self._pre.clear(W) or self._static_valid(W)

    # ---- placing -----------------------------------------------------------------------
    def _set(self, n: int, T: np.ndarray) -> None:
        obj = self._objs[n]
        if self._turn[n]:
            obj.setRotation(T[:3, :3])
        obj.setTranslation(T[:3, 3])

    # ---- broad phase -------------------------------------------------------------------
    def _static_candidates(self, W: np.ndarray) -> tuple[np.ndarray, ...]:
        """Indices (state, sphere, candidate) of sphere-vs-static pairs that may touch.

        Squared point-to-segment distance from expanded dot products, so one matrix
        product per term serves every (sphere, static) pair of every state.
        """
        T = W[:, self._sph_shape, :3, :]
        X = T[..., 3] + T[..., 2] * self._sph_z[:, None]
        t = X @ self._ut - self._au
        tc = np.minimum(np.maximum(t, 0.0), self._len)
        m = np.einsum("...i,...i->...", X, X)[..., None] + self._k2
        m -= 2.0 * (X @ self._at)
        m -= tc * (2.0 * t - tc)
        hit = m <= 0.0
        if not hit.any():
            return _EMPTY3
        return np.nonzero(hit)

    def _static_pairs(self, W: np.ndarray) -> list[tuple[int, int]]:
        """(shape, static row) pairs of one state whose enclosing sphere and capsule may touch."""
        X = W[self.moving_shapes, :3, 3]
        t = X @ self._ut - self._au
        tc = np.minimum(np.maximum(t, 0.0), self._len)
        m = np.einsum("...i,...i->...", X, X)[:, None] + self._k1
        m -= 2.0 * (X @ self._at)
        m -= tc * (2.0 * t - tc)
        i, c = np.nonzero(m <= 0.0)
        return list(zip(self.moving_shapes[i].tolist(), self.candidates[c].tolist(), strict=True))

    def _static_valid(self, W: np.ndarray) -> bool:
        """Exact robot-vs-static verdict for one state (moving shapes; FCL on the coarse survivors)."""
        return self._state_valid(W, self._static_pairs(W), [])

    def _self_candidates(self, W: np.ndarray) -> tuple[np.ndarray, ...]:
        """Indices (state, self pair) of self pairs whose enclosing spheres touch."""
        if not len(self._self_i):
            return _EMPTY2
        d = self._self_diff @ W[:, :, :3, 3]
        hit = np.einsum("...i,...i->...", d, d) <= self._self_reach2
        if not hit.any():
            return _EMPTY2
        return np.nonzero(hit)

    # ---- narrow phase ------------------------------------------------------------------
    def _static_hit(self, n: int, row: int) -> bool:
        """FCL verdict for shape ``n`` (placed) against static ``row``, with its contact rule."""
        rule = self.rules.rule(n, row)
        if rule is SKIP:
            return False
        if not fcl.collide(self._objs[n], self.scene.table.objects[row], self._plain, self._scratch):
            return False
        return rule is None or bool(fcl.collide(self._objs[n], rule, self._plain, self._scratch))

    def _state_valid(self, W: np.ndarray, static_pairs: list[tuple[int, int]], self_pairs: list[int]) -> bool:
        placed = set(self.fixed_shapes)
        for p in self_pairs:
            a, b = self._pair_list[p]
            if a not in placed:
                self._set(a, W[a])
                placed.add(a)
            if b not in placed:
                self._set(b, W[b])
                placed.add(b)
            if fcl.collide(self._objs[a], self._objs[b], self._plain, self._scratch):
                return False
        for n, row in static_pairs:
            if n not in placed:
                self._set(n, W[n])
                placed.add(n)
            if self._static_hit(n, row):
                return False
        return True

    def _first_invalid(self, W: np.ndarray, with_self: bool = True) -> int:
        """Index of the first invalid state of the batch ``W`` (n, k, 4, 4), or -1."""
        ss, bs, cs = self._static_candidates(W)
        ts, ps = self._self_candidates(W) if with_self else _EMPTY2
        if not len(ss) and not len(ts):
            return -1
        if len(W) == 1:
            static = sorted(set(zip(self._sph_shape[bs].tolist(), self.candidates[cs].tolist(), strict=True)))
            own = sorted(set(ps.tolist()))
            return -1 if self._state_valid(W[0], static, own) else 0
        shape = self._sph_shape[bs]
        row = self.candidates[cs]
        for s in np.unique(np.concatenate([ss, ts])).tolist():
            m = ss == s
            static = sorted(set(zip(shape[m].tolist(), row[m].tolist(), strict=True)))
            if not self._state_valid(W[s], static, sorted(set(ps[ts == s].tolist()))):
                return int(s)
        return -1

    # ---- queries -------------------------------------------------------------------------
    def is_valid(self, q: np.ndarray) -> bool:
        """True if ``q`` is collision-free."""
        self.checks += 1
        if self._fixed_contacts:
            return False
        fast = self._lazy.get(1)
        if fast is not None:
            hit = fast.first_hit(q)
            if hit is None:
                return True
            if hit[1]:
                return False
            W = self.scene.placement.poses(q, self.stance)
            if self._confirmed(W, hit[0]):
                return False
        else:
            W = self.scene.placement.poses(q, self.stance)
        return self._exact_valid(W)

    def _exact_valid(self, W: np.ndarray) -> bool:
        """The FCL verdict for one state from its poses (self pairs, then statics)."""
        _, ps = self._self_candidates(W[None])
        if len(ps) and not self._state_valid(W, [], ps.tolist()):
            return False
        return self._static_ok(W)

    def _confirmed(self, W: np.ndarray, hit: tuple[str, int, int]) -> bool:
        """True if FCL finds the pair the padded pass stopped at in collision."""
        kind, a, b = hit
        self._set(a, W[a])
        if kind == "self":
            self._set(b, W[b])
            return bool(fcl.collide(self._objs[a], self._objs[b], self._plain, self._scratch))
        return self._static_hit(a, b)

    def _valid_fast(self, q: np.ndarray) -> bool:
        """``is_valid`` through the one-call pass, without counting."""
        assert self._fast is not None
        hit = self._fast.first_hit(q)
        if hit is None:
            return True
        if hit[1]:
            return False
        W = self.scene.placement.poses(q, self.stance)
        return not self._confirmed(W, hit[0]) and self._exact_valid(W)

    def are_valid(self, Q: np.ndarray) -> np.ndarray:
        """Validity of every row of ``Q`` (one batched pass; counts ``len(Q)`` checks)."""
        Q = np.asarray(Q, dtype=float)
        self.checks += len(Q)
        ok = np.zeros(len(Q), dtype=bool)
        if self._fixed_contacts or not len(Q):
            return ok
        if self._lazy.get(len(Q)) is not None:
            return np.array([self._valid_fast(q) for q in Q], dtype=bool)
        W = self.scene.placement.poses_batch(Q, self.stance)
        ok[:] = True
        start = 0
        while start < len(Q):
            bad = self._first_invalid(W[start:])
            if bad < 0:
                break
            ok[start + bad] = False
            start += bad + 1
        return ok

    def is_motion_valid(self, q1: np.ndarray, q2: np.ndarray, resolution: float | None = None) -> bool:
        """True if every sample of q1 -> q2 (both ends included, max joint step ``resolution``) is valid.

        Samples are judged coarse to fine (bisection order) in growing batches, so a
        blocked segment fails early; ``checks`` grows by the samples up to the first hit.
        """
        q1 = np.asarray(q1, dtype=float)
        q2 = np.asarray(q2, dtype=float)
        step = self.resolution if resolution is None else float(resolution)
        n = max(1, int(np.ceil(np.abs(q2 - q1).max() / step)))
        if self._fixed_contacts:
            self.checks += 1
            return False
        t = np.asarray(bisection_order(n), dtype=float) / n
        Q = q1 + t[:, None] * (q2 - q1)
        if self._lazy.get(len(Q)) is not None:
            for i, q in enumerate(Q):
                if not self._valid_fast(q):
                    self.checks += i + 1
                    return False
            self.checks += len(Q)
            return True
        start, c = 0, 0
        while start < len(Q):
            size = CHUNKS[min(c, len(CHUNKS) - 1)]
            W = self.scene.placement.poses_batch(Q[start:start + size], self.stance)
            bad = self._first_invalid_in_order(W)
            if bad >= 0:
                self.checks += bad + 1
                return False
            self.checks += len(W)
            start += size
            c += 1
        return True

    def _first_invalid_in_order(self, W: np.ndarray) -> int:
        """First invalid state of ``W`` (n, k, 4, 4): self pairs batched, then the C++ prefilter per state."""
        ts, ps = self._self_candidates(W)
        by_state: dict[int, list[int]] = {}
        for s, p in zip(ts.tolist(), ps.tolist(), strict=True):
            by_state.setdefault(s, []).append(p)
        for s in range(len(W)):
            own = by_state.get(s)
            if own and not self._state_valid(W[s], [], own):
                return s
            if not self._static_ok(W[s]):
                return s
        return -1

    # ---- reports -------------------------------------------------------------------------
    def _static_contact(self, n: int, row: int) -> Contact | None:
        rule = self.rules.rule(n, row)
        if rule is SKIP:
            return None
        res = fcl.CollisionResult()
        if not fcl.collide(self._objs[n], self.scene.table.objects[row], self._request, res):
            return None
        depth = float(res.contacts[0].penetration_depth) if res.contacts else 0.0
        if rule is not None:
            far = fcl.CollisionResult()
            if not fcl.collide(self._objs[n], rule, self._request, far):
                return None
            depth = float(far.contacts[0].penetration_depth) if far.contacts else depth
        return static_contact(self._shapes[n], self.scene.table.entries[row], depth)

    def _self_pair_contact(self, a: int, b: int, with_depth: bool) -> Contact | None:
        res = fcl.CollisionResult()
        if not fcl.collide(self._objs[a], self._objs[b], self._request, res):
            return None
        depth = float(res.contacts[0].penetration_depth) if res.contacts and with_depth else 0.0
        return self_contact(self._shapes[a], self._shapes[b], depth)

    def _fixed_static_contacts(self, rows: np.ndarray) -> list[Contact]:
        out = []
        for n in sorted(self.fixed_shapes):
            for row in rows.tolist():
                c = self._static_contact(n, row)
                if c is not None:
                    out.append(c)
        return out

    def report(self, q: np.ndarray) -> list[Contact]:
        """All colliding pairs at ``q``: robot vs truss and obstacles, then self-collisions.

        Within each group, pairs are in (shape, static row) order.
        """
        W = self.scene.placement.poses(q, self.stance)
        for n in self.moving_shapes.tolist():
            self._set(n, W[n])
        _, bs, cs = self._static_candidates(W[None])
        pairs = sorted(set(zip(self._sph_shape[bs].tolist(), self.candidates[cs].tolist(), strict=True)))
        found = [c for n, row in pairs if (c := self._static_contact(n, row)) is not None]
        _, ps = self._self_candidates(W[None])
        own = sorted(set(ps.tolist()))
        selfs = [c for p in own
                 if (c := self._self_pair_contact(int(self._pairs[p, 0]), int(self._pairs[p, 1]), True)) is not None]
        fixed = [c for c in self._fixed_contacts if c.kind != "self"]
        return fixed + found + [c for c in self._fixed_contacts if c.kind == "self"] + selfs


