"""Relay carrying in the sequence planner: every member goes from the rack to its seat along a chain of
standing robots (:mod:`trussmp.assembly.relay`), and no robot ever steps while it holds one.

List scheduling over members: for each eligible member, the chains to each of its install stands,
robots assigned to their stands (one standing there takes it, else the first to get there), the
chain's estimated end; the earliest goes first. Its robots' empty-handed walks are SIPP legs of the
mission layer against every ball head another robot grips, then the pick at the one rack (serial),
the handovers and the install follow on the common clock; a robot of a chain keeps its stand until
the relay is over. A robot standing where a tried member seats steps aside when nothing can go.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..mission.timeline import INF
from .legs import Structure, earliest_seat, plan_leg
from .problem import NewMember
from .relay import HANDOVER_RANGE_OF_REACH, PICK_RANGE_OF_REACH, Avoid, RelayGeometry, RelayRanges


def run_relay(c: Any) -> tuple[RelayGeometry, int]:
    """Plan every member as a relay (module docstring); ``c`` holds the sequence planner's shared state (the
    plan, options, robots' positions and free times, reservations, the insertion checks). Returns the chain
    geometry and the fewest stands a chain may have, for the lower bound."""
    plan, o, names, res = c.plan, c.o, c.names, c.res
    rpos, tfree, tasks, stats = c.rpos, c.tfree, c.tasks, c.stats
    refused, remaining, ready, installed = c.refused, c.remaining, c.ready, c.installed
    committed, scene, version, free_cache = c.committed, c.scene, c.version, c.free_cache
    structure, free_sweep, blocks_later, _hits_strut = c.structure, c.free_sweep, c.blocks_later, c._hits_strut
    _near, pos, depot, problem = c._near, c.pos, c.depot, c.problem
    reach, cache, Install = c.reach, c.cache, c.Install
    # ---- relay carrying: no robot steps while it holds a member ----------------------------------
    ranges = RelayRanges(
        o.pick_range_m if o.pick_range_m is not None else PICK_RANGE_OF_REACH * reach,
        o.handover_range_m if o.handover_range_m is not None else HANDOVER_RANGE_OF_REACH * reach,
        tuple(float(x) for x in pos[depot.node] + np.asarray(o.rack_offset, float)))  # type: ignore[arg-type]
    plan.ranges = ranges
    geo = RelayGeometry(pos, depot.node, ranges)
    min_len = 1 if (o.solo == "allowed" or len(names) == 1) else 2
    hold = dict.fromkeys(names, 0.0)  # a robot of a chain stays on its stand until the relay ends
    since = dict.fromkeys(names, 0.0)  # since when it stands where it stands
    rack: list[tuple[float, float]] = []  # pick slots at the one rack (serial)
    relay_tasks: dict[str, list[dict[str, Any]]] = tasks
    if o.carry == "relay":
        res[depot.node] = [(0.0, INF, "rack")]  # the rack stands over the depot's ball head: no robot grips it

    avoid = Avoid.of(o.avoid)  # stands the joint level found unworkable, per member

    def install_stands(m: NewMember, nodes: frozenset[int], banned: bool = True) -> set[int]:
        st_blocked = problem.target.blocked_nodes
        no = avoid[m.key].installs if banned and m.key in avoid else frozenset()
        return {s for s in nodes if s not in (m.a, m.b, depot.node) and s not in st_blocked and s not in no
                and _near(s, m)}

    def avail(r: str, s: int, st: Structure) -> float:
        if rpos[r] == s:
            return tfree[r]
        return max(tfree[r], hold[r]) + st.travel(rpos[r], s)

    def assign(chain: tuple[int, ...], st: Structure) -> tuple[list[str], list[float]] | None:
        """Robots for the chain's stands: a robot standing on one takes it, the rest go to the robot that
        gets there first (estimated; ties by name)."""
        who: list[str | None] = [None] * len(chain)
        for i, s in enumerate(chain):
            for r in names:
                if rpos[r] == s:
                    who[i] = r
        used = {r for r in who if r is not None}
        for i, s in enumerate(chain):
            if who[i] is None:
                opts = sorted((avail(r, s, st), names.index(r), r) for r in names if r not in used)
                if not opts or opts[0][0] >= INF:
                    return None
                who[i] = opts[0][2]
                used.add(opts[0][2])
        ws = [w for w in who if w is not None]
        return ws, [avail(r, s, st) for r, s in zip(ws, chain, strict=True)]

    def rack_slot(t: float) -> float:
        """Earliest start >= t of a pick that overlaps no other at the rack."""
        for _ in range(len(rack) + 2):
            clash = [hi for lo, hi in rack if lo < t + o.pick_s - 1e-9 and hi > t + 1e-9]
            if not clash:
                return t
            t = max(clash)
        return t

    def seat_start(m: NewMember, seat_nodes: tuple[int, ...], t_arr: float, resv: dict, me: str) -> float | None:
        """When the member may seat (the rack's hold on the depot's ball head aside)."""
        return earliest_seat(m.key, seat_nodes, t_arr, ready, committed, _hits_strut, resv, me, o.install_s,
                             ignore=("rack",))

    def relay_reason(m: NewMember, nodes: frozenset[int]) -> str:
        """Why member ``m`` has no relay on the structure ``nodes`` (which is all there will be)."""
        if not (m.a in nodes or m.b in nodes):
            return "neither of its ball heads is ever in place"
        ins = install_stands(m, nodes)
        if not ins and install_stands(m, nodes, banned=False):
            return "every install stand within reach of both its ends was unworkable at joint level"
        if not ins:
            return f"no ball head within reach ({reach:.3f} m) of both its ends"
        need = geo.hops_needed(nodes, {m.a, m.b}, ins, min_len, avoid.get(m.key))
        if need is None and m.key in avoid and geo.hops_needed(nodes, {m.a, m.b}, ins, min_len) is not None:
            return "every relay chain to its install stands had a pick or handover unworkable at joint level"
        k = len(names)
        if need is None and min_len > 1 and geo.hops_needed(nodes, {m.a, m.b}, ins) == 1:
            return ("only a robot picking and installing it alone reaches it (solo installs are for a team of one: "
                    "options.solo allowed)")
        if need is None:
            return (f"no stand within reach of both its ends is linked to the rack by stands within the handover "
                    f"range ({ranges.handover_m:.3f} m) of each other and the pick range ({ranges.pick_m:.3f} m)")
        if k == 1:
            return (f"no stand within reach ({reach:.3f} m) of both its ends is within the pick range "
                    f"({ranges.pick_m:.3f} m) of the rack at node {depot.node}: a relay of {need} robots is needed")
        return f"it needs a relay of {need} robots, the team has {k}"

    def relay_candidates(nodes: frozenset[int], st: Structure) -> list[tuple]:
        cands = []
        prefer = set(rpos.values())
        for m in sorted(remaining.values(), key=lambda m: m.key):
            if m.key in refused or not (m.a in nodes or m.b in nodes):
                continue
            ins = install_stands(m, nodes)
            if not ins:
                continue
            ends_in = [n for n in (m.a, m.b) if n in ready]
            best = None
            for s, chain in sorted(geo.chains(nodes, {m.a, m.b}, ins, len(names), prefer, min_len,
                                              avoid.get(m.key)).items()):
                got = assign(chain, st)
                if got is None:
                    continue
                who, arr = got
                t = max(arr[0], rack_slot(arr[0])) + o.pick_s
                for a_i in arr[1:]:
                    t = max(t, a_i) + o.handover_s
                est = max(t, max(ready[n] for n in ends_in)) + o.install_s
                key = (est, len(chain), s)
                if best is None or key < best[0]:
                    best = (key, chain, who)
            if best is None:
                continue
            unlock = sum(1 for y in remaining.values() if y.key != m.key and (set(y.key) & set(m.key)) - set(ready))
            cands.append((best[0][0], -unlock, m.key, best[1], best[2], m))
        cands.sort(key=lambda c: c[:3])
        return cands

    def try_relay(st: Structure, m: NewMember, chain: tuple[int, ...], who: list[str], sw: tuple) -> bool:
        """Plan the chain's walks, the pick, the handovers and the install; commit if every leg is found."""
        sweep, a, b, new_node, _free = sw
        seat_nodes = (a,) if new_node is not None else (a, b)
        resv = {n: list(v) for n, v in res.items()}
        arrivals: list[float] = []
        moves: list[tuple[str, list[int], float, float]] = []
        for r, s in zip(who, chain, strict=True):
            if rpos[r] == s:
                arrivals.append(tfree[r])
                continue
            t_go = max(tfree[r], hold[r])
            x = rpos[r]
            resv[x] = [iv for iv in resv.get(x, []) if not (iv[2] == r and iv[1] >= INF)] + [(since[r], t_go, r)]
            leg = plan_leg(st, r, x, s, t_go, resv, o, stats)
            if leg is None:
                return False
            route, t_arr, occ = leg
            for node, ivs in occ.items():
                for lo, hi in ivs:
                    resv.setdefault(node, []).append((lo, hi, r))
            resv.setdefault(s, []).append((t_arr, INF, r))
            arrivals.append(t_arr)
            moves.append((r, route, t_go, t_arr))
        p0 = rack_slot(arrivals[0])
        pick_t = (p0, p0 + o.pick_s)
        t = pick_t[1]
        hos: list[tuple[float, float]] = []
        for a_i in arrivals[1:]:
            h0 = max(t, a_i)
            hos.append((h0, h0 + o.handover_s))
            t = h0 + o.handover_s
        s0 = seat_start(m, seat_nodes, t, resv, who[-1])
        if s0 is None:
            return False
        inst_t = (s0, s0 + o.install_s)
        # commit
        res.clear()
        res.update(resv)
        for node in seat_nodes:
            res.setdefault(node, []).append((inst_t[0], inst_t[1], who[-1]))
        rack.append(pick_t)
        for r, route, t_go, t_arr in moves:
            relay_tasks[r].append({"task": "move", "nodes": route, "t": [t_go, t_arr]})
            rpos[r], since[r] = route[-1], t_arr
        key = [m.a, m.b]
        ends = [pick_t[1]] + [h[1] for h in hos] + [inst_t[1]]
        relay_tasks[who[0]].append({"task": "pick", "depot": depot.node, "member": m.kind, "length": m.length,
                                    "between": key, "stand": chain[0], "t": list(pick_t)})
        for i, h in enumerate(hos):
            g, tk = who[i], who[i + 1]
            relay_tasks[g].append({"task": "handover", "partner": tk, "role": "give", "between": key,
                                   "stand": chain[i], "t": list(h)})
            relay_tasks[tk].append({"task": "handover", "partner": g, "role": "take", "between": key,
                                    "stand": chain[i + 1], "t": list(h)})
        relay_tasks[who[-1]].append({"task": "install", "between": [a, b], "member": m.kind, "stand": chain[-1],
                                     "t": list(inst_t)})
        relay_tasks[who[-1]].append({"task": "release", "t": [inst_t[1], inst_t[1]]})
        for i, r in enumerate(who):  # its part ends with the handover it gives (the installer's: the install)
            tfree[r] = ends[i + 1]
            hold[r] = inst_t[1]
        plan.installs.append(Install(len(plan.installs), m.a, m.b, m.kind, who[-1], chain[-1], new_node, pick_t, inst_t,
                                     sweep.kind, sweep.direction, tuple(zip(who, chain, strict=True)), tuple(hos)))
        committed.append((m, sweep, inst_t[1]))
        installed.append(m.key)
        scene.add_strut(m.a, m.b, m.radius)
        version[0] += 1
        free_cache.clear()
        if new_node is not None:
            ready[new_node] = inst_t[1]
            scene.add_node(new_node)
            res.setdefault(new_node, []).append((0.0, inst_t[1], "new ball head"))
        del remaining[m.key]
        return True

    def relay_step_aside(st: Structure, skip: set[str], tried: list[tuple[int, int]]) -> str | None:
        """A robot standing on a ball head a member tried now seats on steps, once its relay is over, to the
        nearest ball head no member still to come seats on (failing that: none of the first three tried, or
        of the first one)."""
        blockers = {n for key in tried for n in key}
        every = {depot.node} | {n for m in remaining.values() for n in m.key}
        tiers = [every, {n for key in tried[:3] for n in key} | {depot.node}, set(tried[0]) | {depot.node}]
        for avoid in tiers:
            for r in sorted(names, key=lambda r: (max(tfree[r], hold[r]), names.index(r))):
                x = rpos[r]
                if r in skip or x not in blockers:
                    continue
                others = {rpos[w] for w in names if w != r}
                spots = sorted((n for n in st.ids if n not in avoid and n not in others),
                               key=lambda n: (st.travel(x, n), n))
                for n in spots:
                    if st.travel(x, n) >= INF:
                        break
                    t_go = max(tfree[r], hold[r])
                    resv = {k: list(v) for k, v in res.items()}
                    resv[x] = [iv for iv in resv.get(x, []) if not (iv[2] == r and iv[1] >= INF)] + \
                        [(since[r], t_go, r)]
                    leg = plan_leg(st, r, x, n, t_go, resv, o, stats)
                    if leg is None:
                        continue
                    route, t_arr, occ = leg
                    for node, ivs in occ.items():
                        for lo, hi in ivs:
                            resv.setdefault(node, []).append((lo, hi, r))
                    resv.setdefault(n, []).append((t_arr, INF, r))
                    res.clear()
                    res.update(resv)
                    relay_tasks[r].append({"task": "move", "nodes": route, "t": [t_go, t_arr]})
                    rpos[r], since[r], tfree[r], hold[r] = n, t_arr, t_arr, t_arr
                    stats["step_asides"] = stats.get("step_asides", 0) + 1
                    return r
        return None

    def relay_loop() -> None:
        stepped: set[str] = set()
        while remaining:
            stats["dispatches"] += 1
            if stats["dispatches"] > o.max_dispatches:
                plan.reason = f"work budget of {o.max_dispatches} dispatches spent with {len(remaining)} members left"
                return
            nodes = frozenset(ready)  # ball heads still to arrive are forbidden until they do (res)
            st = structure(nodes)
            stats["structures"] = len(cache)
            cands = relay_candidates(nodes, st)
            ordered: list[tuple[tuple, tuple]] = []
            deferred: list[tuple[tuple, tuple]] = []
            for c in cands:
                sw = free_sweep(c[5], c[3][-1])
                if sw[0] is None:
                    continue
                (deferred if blocks_later(c[5]) is not None else ordered).append((c, sw))
            ordered += deferred
            done = False
            for c, sw in ordered[:o.tries_per_dispatch]:
                if try_relay(st, c[5], c[3], c[4], sw):
                    done = True
                    break
            if done:
                stepped.clear()
                continue
            if not ordered:
                for m in sorted(remaining.values(), key=lambda m: m.key):
                    ins = install_stands(m, nodes)
                    why = relay_reason(m, nodes)
                    if ins and geo.chains(nodes, {m.a, m.b}, ins, len(names), min_len=min_len, avoid=avoid.get(m.key)):
                        s = min(ins, key=lambda s: (np.linalg.norm(pos[s] - pos[m.a]), s))
                        fs = free_sweep(m, s) if (m.a in ready or m.b in ready) else (None, why)
                        why = fs[1] if fs[0] is None else "no relay could be planned"
                    refused[m.key] = why
                return
            stats["waits"] += 1
            moved = relay_step_aside(st, stepped, [c[2] for c, _sw in ordered])
            if moved is None:
                for c, _sw in ordered:
                    refused[c[2]] = "no relay's walks or seat found: the other robots' stands are in the way"
                plan.reason = (f"{len(remaining)} member(s) left: no relay's walks or seat found (robots in the way); "
                               f"first: {ordered[0][0][2][0]}-{ordered[0][0][2][1]}")
                return
            stepped.add(moved)

    relay_loop()
    return geo, min_len

__all__ = ["run_relay"]
