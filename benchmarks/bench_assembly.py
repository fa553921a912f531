"""The seed's Sec. 5 on the paper truss: transfer robot -> assembly robot -> member installed at strut 20-13.

Writes benchmarks/results/sec5/ (the run's output folder: mission.json, truss.json,
truss_after.json, one plan folder per robot with its payload URDF), checks it from the
files alone, and writes benchmarks/results/sec5_curves.csv (the member centre in the
assembly frame: t, x, y, z, speed, omega_*, alpha_*; SI), sec5_fig19_21.png (angular
velocity and acceleration), sec5_fig22.png (displacement and velocity) and sec5.md (the
paper's statements beside the measured values, and the run's times).

    nice python benchmarks/bench_assembly.py [--repeats 3]
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _common import RESULTS, atomic_write, machine, spread, versions

from trussmp.assembly.drives import drive_joints
from trussmp.assembly.folder import check_assembly_folder, write_sec5_folder
from trussmp.assembly.sec5 import STRUT, TABLE5, build_sec5, member_curves, sec5_joints


def curves_csv(c: dict[str, np.ndarray]) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["t", "x", "y", "z", "speed", "omega_x", "omega_y", "omega_z", "alpha_x", "alpha_y", "alpha_z"])
    speed = np.linalg.norm(c["vel"], axis=1)
    for i, t in enumerate(c["t"]):
        w.writerow([f"{t:.4f}", *(f"{v:.9f}" for v in c["pos"][i]), f"{speed[i]:.9f}",
                    *(f"{v:.9f}" for v in c["omega"][i]), *(f"{v:.9f}" for v in c["alpha"][i])])
    return buf.getvalue()


def figures(c: dict[str, np.ndarray], out19: Path, out22: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = c["t"]
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, lab in enumerate("xyz"):
        ax[0].plot(t, np.degrees(c["omega"][:, k]), label=f"omega_{lab}")
        ax[1].plot(t, np.degrees(c["alpha"][:, k]), label=f"alpha_{lab}")
    ax[0].set_ylabel("angular velocity (deg/s)")
    ax[1].set_ylabel("angular acceleration (deg/s^2)")
    ax[1].set_xlabel("t (s)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right")
        for x in (3, 4.5, 6, 9, 12):
            a.axvline(x, color="0.8", lw=0.8)
    fig.suptitle("Member centre, assembly frame: motion2 (3-6 s, about z), motion3 (6-12 s, about y)")
    fig.tight_layout()
    fig.savefig(out19, dpi=110)
    plt.close(fig)
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, lab in enumerate("xyz"):
        ax[0].plot(t, c["pos"][:, k] - c["pos"][0, k], label=f"{lab} - {lab}(0)")
        ax[1].plot(t, c["vel"][:, k], label=f"v_{lab}")
    ax[1].plot(t, np.linalg.norm(c["vel"], axis=1), "k--", label="speed")
    ax[0].set_ylabel("displacement (m)")
    ax[1].set_ylabel("velocity (m/s)")
    ax[1].set_xlabel("t (s)")
    for a in ax:
        a.grid(alpha=0.3)
        a.legend(loc="upper right")
    fig.suptitle("Member centre displacement and velocity (Fig. 22 of the seed)")
    fig.tight_layout()
    fig.savefig(out22, dpi=110)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    times: dict[str, list[float]] = {"build": [], "write": [], "check": []}
    folder = RESULTS / "sec5"
    check = None
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        scene = build_sec5()
        t1 = time.perf_counter()
        write_sec5_folder(scene, folder)
        t2 = time.perf_counter()
        check = check_assembly_folder(folder)
        t3 = time.perf_counter()
        times["build"].append(t1 - t0)
        times["write"].append(t2 - t1)
        times["check"].append(t3 - t2)
    assert check is not None
    print(check.summary())
    if not check.ok:
        raise SystemExit("the Sec. 5 run does not pass its check")
    t, _Q = sec5_joints(scene)
    c = member_curves(scene, t)
    atomic_write(RESULTS / "sec5_curves.csv", curves_csv(c))
    figures(c, RESULTS / "sec5_fig19_21.png", RESULTS / "sec5_fig22.png")
    qd = drive_joints(scene.drives, scene.joints(), t, 1)
    atomic_write(RESULTS / "sec5.md", report(scene, c, qd, check, times))
    print((RESULTS / "sec5.md").read_text())


def _peak_time(t: np.ndarray, y: np.ndarray, lo: float, hi: float) -> float:
    m = (t >= lo) & (t <= hi)
    return float(t[m][int(np.argmax(np.abs(y[m])))])


def report(scene, c, qd, check, times) -> str:
    t, om, al, v = c["t"], c["omega"], c["alpha"], c["vel"]
    wn, vn = np.linalg.norm(om, axis=1), np.linalg.norm(v, axis=1)
    s03 = (t <= 3.0)
    m36 = (t > 3.0) & (t < 6.0)
    m612 = (t > 6.0) & (t < 12.0)
    off36 = float(np.abs(om[m36][:, :2]).max() / np.abs(om[m36][:, 2]).max())
    off612 = float(np.abs(om[m612][:, [0, 2]]).max() / np.abs(om[m612][:, 1]).max())
    pos = c["pos"]
    d36 = pos[t.searchsorted(6.0)] - pos[t.searchsorted(3.0)]
    d612 = pos[-1] - pos[t.searchsorted(6.0)]
    peak = {}
    for (robot, joint, t0, t1, ang) in TABLE5:
        i = scene.robots[robot].joint_names.index(joint)
        mean = abs(ang) / (t1 - t0)
        peak[(robot, joint)] = (float(np.degrees(np.abs(qd[robot][:, i]).max())),
                                _peak_time(t, qd[robot][:, i], t0, t1), 1.5 * mean, mean)
    B = scene.bases["assembly"]
    turn36 = float(np.degrees(np.trapezoid(om[m36][:, 2], t[m36])))
    turn612 = float(np.degrees(np.trapezoid(om[m612][:, 1], t[m612])))
    rows = [
        ("standby 0-3 s (assembly robot still while the transfer robot turns away)",
         f"max member speed {vn[s03].max():.2e} m/s, max angular speed {np.degrees(wn[s03].max()):.2e} deg/s"),
        ("3-6 s: rotation about z (motion2)",
         f"|omega_x|, |omega_y| <= {off36:.1e} x |omega_z| peak; member turns {turn36:.2f} deg about z "
         "(j2's axis is the frame's -z while j1 = +90 deg)"),
        ("peak angular velocity at 4.5 s",
         f"{_peak_time(t, wn, 3, 6):.2f} s, {np.degrees(wn[m36].max()):.2f} deg/s"),
        ("6-12 s: rotation (motion3; the seed says about y in 5.2.2, about x in 5.2.3)",
         f"about y: |omega_x|, |omega_z| <= {off612:.1e} x |omega_y| peak; turns {turn612:.2f} deg"),
        ("peak angular velocity at 9 s", f"{_peak_time(t, wn, 6, 12):.2f} s, {np.degrees(wn[m612].max()):.2f} deg/s"),
        ("zero velocity at 12 s", f"speed {vn[-1]:.2e} m/s, angular speed {np.degrees(wn[-1]):.2e} deg/s"),
        ("3-6 s: the centre point moves along x (Fig. 22)",
         f"displacement (x, y, z) = ({d36[0]:+.3f}, {d36[1]:+.3f}, {d36[2]:+.3f}) m, peak speed at "
         f"{_peak_time(t, vn, 3, 6):.2f} s ({vn[m36].max():.3f} m/s)"),
        ("6-12 s: the centre point moves along x",
         f"displacement ({d612[0]:+.3f}, {d612[1]:+.3f}, {d612[2]:+.3f}) m, "
         f"peak speed at {_peak_time(t, vn, 6, 12):.2f} s "
         f"({vn[m612].max():.3f} m/s)"),
        ("angular acceleration changes with the angular velocity, smoothly",
         f"peaks {np.degrees(np.abs(al[m36]).max()):.1f} deg/s^2 (3-6 s, formula 6 x 90/3^2 = 60), "
         f"{np.degrees(np.abs(al[m612]).max()):.1f} deg/s^2 (6-12 s, 6 x 180/6^2 = 30); they jump at 3, 6 and 12 s "
         "(STEP has zero rate but non-zero acceleration at its ends)"),
    ]
    for (robot, joint), (pk, tp, law, mean) in peak.items():
        rows.append((f"joints turn at 30 deg/s ({robot} {joint})",
                     f"peak {pk:.2f} deg/s at {tp:.2f} s = the STEP law's 1.5 x mean = {law:.1f} deg/s; "
                     f"mean {mean:.1f} deg/s"))
    rows += [
        ("the truss rod reaches the assembly position accurately",
         f"both connectors seated within {1000 * check.seat_error_m:.3f} mm of the ball centres of nodes "
         f"{STRUT[0]} and {STRUT[1]} (checked from the files)"),
        ("transfer robot disengages from the member within 0-3 s",
         f"handover poses agree within {1000 * check.handover[0]:.4f} mm / {check.handover[1]:.4f} deg at t = 0; "
         "no contact between the robots at any of the checked times"),
    ]
    R = B[:3, :3]
    lines = [
        "# The seed's Sec. 5: transfer robot hands a member to the assembly robot, which installs it",
        "",
        "`nice python benchmarks/bench_assembly.py` (output folder `sec5/`, curves `sec5_curves.csv`,",
        "figures `sec5_fig19_21.png` and `sec5_fig22.png`).",
        "",
        f"Site: strut position **{STRUT[0]}-{STRUT[1]}** of the paper truss (top-layer lateral member,"
        " 991.44 mm); assembly robot (`models/assembly_robot.yaml`) on node "
        f"{scene.nodes['assembly']}, transfer robot (`models/transfer_robot.yaml`) on node {scene.nodes['transfer']}."
        " The paper's figures name no site; this one was chosen because the Table 5 drives install it without any"
        " collision (docs/assembly.md).",
        "",
        "Drives (Table 5, STEP increments): motion1 = transfer `j3` (its 360 deg knee) STEP(0, 0, 3, -90 deg);"
        " motion2 = assembly `j2` (its second rotating cell, 360 deg yaw) STEP(3, 0, 6, 90 deg); motion3 = assembly"
        " `j1` (its 180 deg cell) STEP(6, 0, 12, -180 deg), from +90 to -90 deg.",
        "",
        "Frame of the curves: the assembly frame, gripper A's docking frame on node 12 (z = its approach, y = the"
        " axis of j1); its axes in world coordinates: x = ({:+.3f}, {:+.3f}, {:+.3f}), y = ({:+.3f}, {:+.3f}, {:+.3f}),"
        " z = ({:+.3f}, {:+.3f}, {:+.3f}).".format(*R[:, 0], *R[:, 1], *R[:, 2]),
        "",
        "| the seed says | measured here |",
        "|---|---|",
        *(f"| {a} | {b} |" for a, b in rows),
        "",
        "Discrepancies and why:",
        "",
        "* **30 deg/s vs 45 deg/s.** Table 5's STEP drives move 90 deg in 3 s and 180 deg in 6 s: a mean of 30 deg/s,"
        " the speed the seed states. The STEP cubic peaks at 1.5 x its mean in the middle of its interval, so the"
        " joints reach 45 deg/s at 1.5 s, 4.5 s and 9 s. A 30 deg/s limit would need 4.5 s and 9 s for the same"
        " moves. The robots' module files therefore state 45 deg/s; the seed's `5*pi/3 rad/s` is 300 deg/s and"
        " matches neither.",
        "* **Axis of the 6-12 s rotation.** Sec. 5.2.2 says the member turns about y, Sec. 5.2.3 says the overall"
        " motion has rotations about z and x only; with the 180 deg cell's axis as y of the assembly frame it is y"
        " here (the other two components stay at rounding level). Which axis the ADAMS model called y is not"
        " recoverable from the paper.",
        "* **Centre point 'along x'.** Both rotations move the member centre on arcs, so its displacement has two"
        " components in each phase (table); the seed's 'changes along the x-axis' describes the dominant one of its"
        " own frame.",
        "* **Table 5's joint names** ('third', 'second', 'first rotation joint') do not match the text's motion1-3"
        " mapping; this run follows the text: motion1 = the transfer robot's 360 deg joint, motion2 = the assembly"
        " robot's second rotating joint, motion3 = its 180 deg joint.",
        "* **What motion1 does.** The seed says both that motion1 'transfers the truss rod to the assembly robot'"
        " and that in 0-3 s the transfer robot's gripper 'is turned 90 deg and separated from the truss rod'. This"
        " run reads the second: the handover happens at 0 s (both grasps hold the member, poses agreeing), the"
        " transfer robot opens at once and motion1 turns its empty gripper away, which is what lets the assembly"
        " robot stand by until 3 s.",
        "* **Standby 0-3 s is exact** (the assembly robot's joints are held), and the transfer robot's gripper never"
        " touches the member tube at all: a gripper body starts `max_ball_radius` (45 mm) from its docking point,"
        " 30 mm clear of the 15 mm tube its (unmodelled) jaws close on.",
        "",
        "Run times (build the scene = base and grip IK; write the folder; check it from the files):",
        "",
        "| step | median (s) | min | max | n |",
        "|---|---|---|---|---|",
    ]
    for k, vals in times.items():
        s = spread(vals)
        lines.append(f"| {k} | {s['median']:.3f} | {s['min']:.3f} | {s['max']:.3f} | {s['n']} |")
    lines += ["", f"Machine: {machine()} (shared with other jobs while measured); "
              f"{versions('numpy', 'pin', 'coal', 'scipy')}.", "", f"Check: {check.summary()}.", ""]
    return "\n".join(lines)


if __name__ == "__main__":
    main()
