"""``trussmp assemble``: plan an assembly sequence and write its folder (all of it, or nothing).

Exit 0 (plan written), 1 (``--execute``: the check of the executed motions from the files failed),
2 (bad input), 3 (no plan, or with ``--execute`` none whose task lists execute; the reason is printed).
A plan that installs a subset (the rest refused, each with its reason) is written only with ``--partial``.
With ``--execute`` the folder also holds ``motion/``, the task lists executed as joint motions
(:mod:`trussmp.assembly.build`).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from .stock import AssemblyInputError, Depot, MemberKind

#: the executed build's mission folder inside the assembly folder (``--execute``)
MOTION_DIR = "motion"


def _depot(spec: str) -> Depot:
    """``NODE`` or ``NODE:NAME=LENGTH[xCOUNT],...`` (lengths in m)."""
    head, _, rest = spec.partition(":")
    try:
        node = int(head)
    except ValueError:
        raise AssemblyInputError(f"--depot: expected NODE[:KIND=LENGTH,...], got {spec[:40]!r}") from None
    kinds = []
    for item in filter(None, rest.split(",")):
        name, eq, val = item.partition("=")
        if not eq or not name:
            raise AssemblyInputError(f"--depot: expected KIND=LENGTH, got {item[:40]!r}")
        val, _, cnt = val.partition("x")
        try:
            length, count = float(val), (int(cnt) if cnt else None)
        except ValueError:
            raise AssemblyInputError(f"--depot: {name[:30]}: expected a length in m, got {val[:30]!r}") from None
        if not (length > 0 and length < 1e6):
            raise AssemblyInputError(f"--depot: {name[:30]}: length must be positive")
        kinds.append(MemberKind(name, length, count=count))
    return Depot(node, tuple(kinds))


def _robots(spec: str, start: Any, depot: int) -> tuple[int, ...]:
    """``N`` robots on the N ball heads nearest the depot (not the depot), or a comma list of start nodes."""
    import numpy as np

    parts = [p for p in spec.split(",") if p]
    try:
        nums = [int(p) for p in parts]
    except ValueError:
        raise AssemblyInputError(f"--robots: expected N or start nodes A,B,..., got {spec[:40]!r}") from None
    if len(nums) == 1 and "," not in spec:
        n = nums[0]
        if not 1 <= n <= 64:
            raise AssemblyInputError(f"--robots: expected 1 to 64 robots, got {n}")
        ids = [i for i in start.node_ids.tolist() if i != depot]
        if depot in start.node_ids.tolist():
            p = start.xyz[start.index(depot)]
            ids.sort(key=lambda i: (round(float(np.linalg.norm(start.xyz[start.index(i)] - p)), 9), i))
        if len(ids) < n:
            raise AssemblyInputError(f"--robots: {n} robots, only {len(ids)} ball heads to start on")
        return tuple(ids[:n])
    return tuple(nums)


class _CheckFailed(Exception):
    """The check of the executed build from its files failed (exit 1, nothing written)."""


def _write(out_dir: Path, plan: Any, problem: Any, d: dict[str, Any], build: Any) -> None:
    """The whole assembly folder, staged and put in place at once (or nothing, if anything fails)."""
    from ..files import AtomicDirectory, atomic_write_text, dumps_strict
    from ..truss import load_truss, save_truss

    with AtomicDirectory(out_dir) as tmp:
        if plan.carry == "relay":  # executable task lists (a stowed plan's robots walk holding members)
            from .export import write_mission

            d["export"] = write_mission(Path(tmp), plan, problem)
        if build is not None:  # the executed motions, as `trussmp mission` writes them, checked from the files
            from ..mission.check import check_mission

            build.motion.save(Path(tmp) / MOTION_DIR)
            check = check_mission(Path(tmp) / MOTION_DIR)
            d["execution"] |= {"folder": MOTION_DIR, "verified": check.ok, "verification": check.summary()}
            if not check.ok:  # raised inside the staging folder: nothing is written
                raise _CheckFailed(check.summary())
        atomic_write_text(Path(tmp) / "assembly.json", dumps_strict(d, indent=1) + "\n")
        save_truss(plan.truss_after, Path(tmp) / "truss_after.json")
        from ..planfolder import same_truss

        if not same_truss(load_truss(Path(tmp) / "truss_after.json"), plan.truss_after):
            raise AssemblyInputError("truss_after.json does not read back as the planned truss")


def _cmd_assemble(args: argparse.Namespace) -> int:
    from ..files import dumps_strict
    from ..planfolder import check_output_dir
    from ..truss import load_truss, resolve_truss_path
    from .sequence import AssemblyOptions, AssemblyProblem, plan_assembly

    start = load_truss(resolve_truss_path(args.truss))
    target = load_truss(resolve_truss_path(args.target))
    depot = _depot(args.depot)
    starts = _robots(args.robots, start, depot.node)
    base = None if args.base is None else frozenset(int(b) for b in args.base.split(",") if b)
    out_dir = Path(args.out).absolute()
    if not (out_dir / "assembly.json").is_file():  # a previous assembly folder is replaced whole
        out_dir = check_output_dir(args.out)
    opts = AssemblyOptions(max_member_m=args.max_member, carry=args.carry, handover_s=args.handover_s,
                           pick_range_m=args.pick_range, handover_range_m=args.handover_range)
    problem = AssemblyProblem(start, target, depot, starts, args.robot or "default", base)
    build, build_s = None, 0.0
    if args.execute:
        from .build import plan_build

        if opts.carry != "relay":
            raise AssemblyInputError("--execute: only relay plans have task lists to execute (--carry relay)")
        if not 1 <= args.rounds <= 1000:
            raise AssemblyInputError(f"--rounds: expected 1 to 1000 executions, got {args.rounds}")
        t0 = time.perf_counter()
        build = plan_build(problem, opts, args.rounds)
        build_s = time.perf_counter() - t0
        plan = build.plan
    else:
        plan = plan_assembly(problem, opts)
    d = plan.to_dict()
    if build is not None:
        d["execution"] = build.record()
    if build is not None and build.status not in ("FOUND", "PARTIAL"):
        if args.json:
            sys.stdout.write(dumps_strict(d | {"time_s": plan.time_s} | ({"build_s": build_s} if build else {})) + "\n")
        else:
            print(f"status {build.status}: {build.reason} ({len(build.rounds)} execution(s), {build_s:.1f} s)")
        return 3
    if not (plan.found or (args.partial and plan.status == "PARTIAL")):
        if args.json:
            sys.stdout.write(dumps_strict(d | {"time_s": plan.time_s} | ({"build_s": build_s} if build else {})) + "\n")
        else:
            partial = plan.status == "PARTIAL"
            hint = f" ({len(plan.installs)} could go in: --partial writes that plan)" if partial else ""
            print(f"status {plan.status}: {plan.reason}{hint}")
        return 3
    assert plan.truss_after is not None
    try:
        _write(out_dir, plan, problem, d, build)
    except _CheckFailed as exc:
        sys.stderr.write(f"trussmp: the independent check of the executed build failed: {str(exc)[:300]}\n")
        return 1
    if args.json:
        sys.stdout.write(dumps_strict(d | {"out": str(out_dir), "time_s": plan.time_s}
                                      | ({"build_s": build_s} if build else {})) + "\n")
    else:
        lb = plan.lower_bound["bound"]
        print(f"{len(plan.installs)} members installed by {len(starts)} robot(s) ({plan.carry}); makespan "
              f"{plan.makespan:.1f} s, lower bound {lb:.1f} s ({plan.makespan / lb:.3f} x); "
              f"planned in {plan.time_s:.1f} s")
        for r in plan.refused:
            print(f"refused {r['member'][0]}-{r['member'][1]}: {r['reason']}")
        if build is not None:
            rounds = len(build.rounds)
            print(f"executed as joint motions in round {rounds} of {args.rounds} ({len(build.avoid)} stand(s) banned; "
                  f"{build_s:.1f} s in all): makespan {build.motion.makespan:.1f} s; {d['execution']['verification']}")
        files = "assembly.json, truss_after.json" + (", mission.yaml, mission_truss.json" if "export" in d else "")
        files += f", {MOTION_DIR}/" if build is not None else ""
        print(f"wrote {out_dir}/: {files}")
    return 0


def register(sub: Any) -> None:
    """Add ``assemble`` to the ``trussmp`` subcommands."""
    a = sub.add_parser("assemble", help="plan the installation order and every robot's tasks for a target truss")
    a.add_argument("--truss", required=True, help="the structure in place (file or paper)")
    a.add_argument("--target", required=True, help="the truss to build: the structure plus new members")
    a.add_argument("--depot", required=True, help="NODE or NODE:KIND=LENGTH[xCOUNT],... (m): the rack's ball head")
    a.add_argument("--robots", required=True, help="N (robots on the ball heads nearest the depot) or A,B,...")
    a.add_argument("--robot", default=None, help="robot module file (default: the default robot)")
    a.add_argument("--base", default=None, help="ball heads fixed to the ground, A,B,... (default: every one in place)")
    a.add_argument("--max-member", type=float, default=None, help="longest member a gripper holds (m)")
    a.add_argument("--carry", choices=("relay", "stowed"), default="relay",
                   help="relay (default): members pass between standing robots, no robot steps holding one; "
                        "stowed: a robot walks with the member stowed on its body (not the shipped robots)")
    a.add_argument("--handover-s", type=float, default=4.0, help="time of one handover at route level (s)")
    a.add_argument("--pick-range", type=float, default=None,
                   help="stand node to racked member centre (m; default: calibrated from the robot's reach)")
    a.add_argument("--handover-range", type=float, default=None,
                   help="giver's node to taker's node (m; default: calibrated from the robot's reach)")
    a.add_argument("--partial", action="store_true",
                   help="write a plan that installs a subset, the rest refused with reasons (exit 0)")
    a.add_argument("--execute", action="store_true",
                   help="also plan the task lists as joint motions (written to motion/, checked from the files); "
                        "a relay whose motion is not found is replanned without the stand where it failed")
    a.add_argument("--rounds", type=int, default=8, help="with --execute: executions of the task lists at most")
    a.add_argument("--out", required=True, help="output folder")
    a.add_argument("--json", action="store_true", help="print one JSON object")
    a.set_defaults(func=_cmd_assemble)
