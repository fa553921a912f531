"""meshcat scenes, static HTML, live server, figures and the view/plot commands."""

from __future__ import annotations

import argparse
import os
import re
import signal
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

import trussmp as tm
from trussmp.errors import MissingExtraError, TrussmpError
from trussmp.motion.trajectory import Trajectory, load_trajectory
from trussmp.progress import progress
from trussmp.robot import load_robot, solve_grip_ik
from trussmp.viz import figures
from trussmp.viz.cli import plan_routes
from trussmp.viz.scene import LiveViewer, OfflineWindow, save_html, scene, show, tubes_mesh

REPO = Path(__file__).resolve().parents[1]
ROUTE = [9, 16, 18, 19, 21]
ALLOWED_URLS = {"http://www.w3.org/1999/xhtml", "http://www.w3.org/2000/svg"}
META = {"aco", "fusion-aco", "gsa"}


def make_trajectory(folder: Path, n: int = 60, duration: float = 4.0) -> tuple[Trajectory, Path]:
    """Gripper A on node 9 (approach +z); swing from a folded pose to docking on node 16."""
    truss = tm.load_truss("paper")
    robot = load_robot("default")
    base = np.eye(4)
    base[:3, 3] = truss.xyz[truss.index(9)]
    q1 = solve_grip_ik(robot, "A", base, truss.xyz[truss.index(16)], [0.0, 0.0, 1.0], rng=0)[0]
    q0 = np.array([q1[0], 0.4, 2.4, 0.4, 0.0])
    s = np.linspace(0.0, 1.0, n)
    h = s * s * (3 - 2 * s)  # smoothstep, as an ADAMS STEP drive
    q = q0 + (q1 - q0) * h[:, None]
    traj = Trajectory(
        list(robot.joint_names), s * duration, q, ["A"] * n, [9] * n, np.repeat(base[None], n, axis=0),
        swings=[{"index": 1, "stance": "A", "holding_node": 9, "from_node": None, "to_node": 16,
                 "t_start": 0.0, "t_end": duration}],
        grips=[{"node": 9, "gripper": "A", "approach": [0, 0, 1], "t": 0.0},
               {"node": 16, "gripper": "B", "approach": [0, 0, 1], "t": duration}],
        route=list(ROUTE), truss_path=truss.source, robot_path=robot.spec.source,
    )
    path = folder / "trajectory.json"
    traj.save(path, folder / "trajectory.csv")
    return load_trajectory(path), path


@pytest.fixture(scope="module")
def traj_file(tmp_path_factory):
    return make_trajectory(tmp_path_factory.mktemp("traj"))


@pytest.fixture(scope="module")
def busy_truss(paper):
    box = tm.Box("crate", center=np.array([1.0, 1.5, 0.25]), size=np.array([0.3, 0.3, 0.3]))
    sph = tm.Sphere("tank", center=np.array([0.5, 2.5, 0.8]), radius=0.2)
    cyl = tm.Cylinder("pipe", start=np.array([0.0, 0.5, 0.9]), end=np.array([2.0, 0.5, 0.9]), radius=0.05)
    return paper.with_obstacles([box, sph, cyl]).with_blocked({3, 12})


def _urls(html: str) -> set[str]:
    return set(re.findall(r"https?://[^\s\"'\\)<>]+", html))


def _paths(vis) -> set[str]:
    return {"/".join(p) for p in _walk_paths(vis.window.tree, ())}


def _walk_paths(node, prefix):
    for name, child in node.items():
        path = (*prefix, name)
        if child.object is not None:
            yield path
        yield from _walk_paths(child, path)


# ---- scene ------------------------------------------------------------------------------
def test_scene_paper_with_routes_obstacles_blocked(busy_truss):
    vis = scene(busy_truss, routes={"astar": ROUTE, "aco": [9, 10, 11, 14, 20, 21]})
    assert isinstance(vis.window, OfflineWindow)
    paths = _paths(vis)
    root = "meshcat/trussmp"
    for expected in ("truss/struts", "truss/nodes", "truss/blocked", "routes/astar", "routes/aco",
                     "routes/start", "routes/goal", "obstacles/000_crate", "obstacles/001_tank", "obstacles/002_pipe"):
        assert f"{root}/{expected}" in paths, expected
    assert not any("/robot/" in p for p in paths)


def test_scene_rejects_unknown_route_node(paper):
    with pytest.raises(TrussmpError, match="999"):
        scene(paper, routes=[9, 16, 999])


def test_truss_is_few_meshes_even_when_large():
    big = tm.cubic_lattice(22, 22, 8, 0.5)
    assert big.n_struts >= 10_000
    vis = scene(big)
    assert len([p for p in _paths(vis) if "/truss/" in p]) <= 3


def test_tubes_mesh_shape():
    v, f = tubes_mesh(np.zeros((3, 3)), np.eye(3), 0.01, sides=6)
    assert v.shape == (36, 3) and f.shape == (36, 3) and f.max() == 35
    assert np.allclose(np.linalg.norm(v[:6], axis=1), 0.01)


def test_scene_with_trajectory_animates_robot_and_grips(traj_file):
    traj, _ = traj_file
    truss = tm.load_truss(traj.truss_path)
    vis = scene(truss, trajectory=traj)
    tree = vis.window.tree
    robot = load_robot(traj.robot_path)
    paths = _paths(vis)
    assert sum("/robot/" in p for p in paths) == len(robot.collision_shapes())
    assert sum("/grips/" in p for p in paths) == 2
    assert tree.animation is not None  # one animation with a clip per shape


def test_save_html_self_contained_and_atomic(traj_file, busy_truss, tmp_path, monkeypatch):
    traj, _ = traj_file
    out = tmp_path / "sub" / "scene.html"
    save_html(out, busy_truss, routes={"astar": ROUTE}, trajectory=traj)
    html = out.read_text(encoding="utf-8")
    assert "new MeshCat.Viewer" in html and "MeshCat" in html[:1_000_000]
    assert len(html) > 800_000  # the viewer JS is inlined
    assert _urls(html) <= ALLOWED_URLS, _urls(html) - ALLOWED_URLS
    assert "fetch(" not in html.split("var viewer")[1]
    assert sorted(p.name for p in out.parent.iterdir()) == ["scene.html"]  # no temporary left behind
    # a failing write leaves the previous file intact
    import trussmp.files as files_mod
    from trussmp.errors import OutputError

    def boom(src, dst):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(files_mod.os, "replace", boom)
    with pytest.raises(OutputError, match=r"scene\.html: cannot write: No space left"):
        save_html(out, busy_truss)
    assert out.read_text(encoding="utf-8") == html
    assert sorted(p.name for p in out.parent.iterdir()) == ["scene.html"]


def test_save_html_paused_at_seeks(traj_file, paper, tmp_path):
    traj, _ = traj_file
    html = save_html(tmp_path / "p.html", paper, trajectory=traj, paused_at=1.5).read_text(encoding="utf-8")
    assert "viewer.animator.seek(1.5)" in html


# ---- live server ------------------------------------------------------------------------
def _server_children(parent: int) -> list[int]:
    out = []
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            cmd = (d / "cmdline").read_bytes().replace(b"\0", b" ")
            stat = (d / "stat").read_text()
        except OSError:
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])
        if b"meshcat_server.py" in cmd and ppid == parent:
            out.append(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        return "Z" not in Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False


def _get(url: str) -> int:
    with urllib.request.urlopen(url, timeout=5) as r:
        return r.status


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_live_servers_take_free_ports_and_stop(paper):
    before = set(_server_children(os.getpid()))
    with show(paper, routes=ROUTE) as a, LiveViewer() as b:
        assert a.url.startswith("http://127.0.0.1:") and b.url.startswith("http://127.0.0.1:")
        assert a.url != b.url and a.zmq_url != b.zmq_url
        assert _get(a.url) == 200 and _get(b.url) == 200
        pids = [a.process.pid, b.process.pid]
        assert all(_alive(p) for p in pids)
    assert a.process.poll() is not None and b.process.poll() is not None
    assert not any(_alive(p) for p in pids)
    assert set(_server_children(os.getpid())) <= before


# ---- commands ---------------------------------------------------------------------------
def _cli(argv: list[str]) -> int:
    """Run ``trussmp ARGV`` through the real main() (view and plot are its own subcommands)."""
    import trussmp.cli as cli

    try:
        return cli.main(argv)
    except SystemExit as exc:
        return int(exc.code or 0)


CLI_SCRIPT = """
import sys
import trussmp.cli as cli
sys.exit(cli.main(sys.argv[1:]))
"""


def test_view_and_plot_are_commands_of_trussmp():
    import trussmp.cli as cli

    parser = cli.build_parser()
    choices = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    assert {"view", "plot"} <= set(choices)


def test_the_seed_planners_are_registered():
    """The figures below draw the seed's planners: they must be there, not skipped."""
    assert set(tm.PLANNERS) >= META


@pytest.mark.parametrize("argv", [
    ["view", "{tmp}/missing.json", "--html", "{tmp}/x.html"],
    ["view", "{tmp}/bad.json", "--html", "{tmp}/x.html"],
    ["view", "{tmp}/orphan.json", "--html", "{tmp}/x.html"],
    ["view", "--truss", "{tmp}/no-truss.json", "--html", "{tmp}/x.html"],
    ["view", "--truss", "paper", "--route", "9,16,999", "--html", "{tmp}/x.html"],
    ["view", "--truss", "paper", "--route", "9,x", "--html", "{tmp}/x.html"],
    ["view", "--html", "{tmp}/x.html"],
    ["view", "--truss", "paper", "--routes-from-planners", "astar,nope", "--start", "9", "--goal", "21",
     "--html", "{tmp}/x.html"],
    ["plot", "route", "--truss", "paper", "--start", "9", "--goal", "21", "--planners", "astar,nope",
     "-o", "{tmp}/r.png"],
    ["plot", "route", "--truss", "paper", "--start", "9", "--goal", "21", "-o", "{tmp}/r.jpg"],
    ["plot", "convergence", "--truss", "paper", "--start", "9", "--goal", "21", "--planners", "astar",
     "-o", "{tmp}/c.png"],
    ["plot", "sweep", "--csv", "{tmp}/none.csv", "-o", "{tmp}/s.png"],
    ["plot", "joints", "{tmp}/bad.json", "-o", "{tmp}/j.png"],
    ["plot", "route", "--truss", "paper", "-o", "{tmp}/r.png"],
])
def test_bad_input_exits_2(argv, tmp_path, capsys):
    (tmp_path / "bad.json").write_text('{"format": "trussmp.trajectory/1", "truss": ', encoding="utf-8")
    (tmp_path / "orphan.json").write_text('{"format": "trussmp.trajectory/1", "truss": "gone.json", '
                                          '"robot": "gone.yaml", "joint_names": ["j1"], "samples": []}',
                                          encoding="utf-8")
    code = _cli([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.startswith("trussmp: error:") and err.count("\n") == 1, err
    assert not (tmp_path / "x.html").exists()


def test_view_html_from_trajectory(traj_file, tmp_path, capsys):
    _, path = traj_file
    out = tmp_path / "v.html"
    assert _cli(["view", str(path), "--html", str(out), "--routes-from-planners", "astar,aco", "--seed", "1"]) == 0
    assert str(out) in capsys.readouterr().out
    html = out.read_text(encoding="utf-8")
    assert _urls(html) <= ALLOWED_URLS


def test_view_truss_preview_html(tmp_path):
    out = tmp_path / "t.html"
    assert _cli(["view", "--truss", "paper", "--route", ",".join(map(str, ROUTE)), "--html", str(out)]) == 0
    assert out.stat().st_size > 800_000


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["ctrl-c", "sigterm"])
def test_view_live_until_stopped(tmp_path, sig):
    script = tmp_path / "run.py"
    script.write_text(CLI_SCRIPT, encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, str(script), "view", "--truss", "paper", "--route", "9,16,18"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # from any shell
    try:
        line = p.stdout.readline()
        m = re.search(r"(http://127\.0\.0\.1:\d+/static/)", line)
        assert m, line + p.stderr.read() if p.poll() is not None else line
        assert _get(m.group(1)) == 200
        servers = _server_children(p.pid)
        assert len(servers) == 1
        p.send_signal(sig)
        assert p.wait(timeout=20) == 0, p.stderr.read()
        deadline = time.time() + 5
        while _alive(servers[0]) and time.time() < deadline:
            time.sleep(0.05)
        assert not _alive(servers[0]), "meshcat server left running"
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


def _listening(pids: list[int]) -> list[tuple[str, int]]:
    """(address, port) of every TCP socket in LISTEN state held by ``pids``, from /proc."""
    import ipaddress

    inodes = set()
    for pid in pids:
        try:
            for fd in Path(f"/proc/{pid}/fd").iterdir():
                try:
                    link = os.readlink(fd)
                except OSError:
                    continue
                if link.startswith("socket:["):
                    inodes.add(link[8:-1])
        except OSError:
            continue
    out = []
    for table in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            f = line.split()
            if f[3] != "0A" or f[9] not in inodes:  # 0A = LISTEN
                continue
            hexaddr, hexport = f[1].split(":")
            raw = bytes.fromhex(hexaddr)
            raw = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4))  # little-endian words
            out.append((str(ipaddress.ip_address(raw)), int(hexport, 16)))
    return out


def _start_view(tmp_path: Path, *extra: str) -> tuple[subprocess.Popen, str]:
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    p = subprocess.Popen([sys.executable, "-m", "trussmp", "view", "--truss", "paper", *extra], cwd=tmp_path,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    line = p.stdout.readline()
    if "meshcat viewer at" not in line:
        p.kill()
        pytest.fail(f"no viewer URL: {line!r} {p.communicate()[1][-2000:]}")
    return p, line


@pytest.mark.skipif(not Path("/proc/net/tcp").is_file(), reason="needs /proc/net")
def test_view_listens_on_localhost_only_and_dies_with_its_parent(tmp_path):
    p, line = _start_view(tmp_path)
    try:
        port = int(re.search(r"http://127\.0\.0\.1:(\d+)/static/", line).group(1))
        servers = _server_children(p.pid)
        assert len(servers) == 1
        socks = _listening([p.pid, *servers])
        ports = {pt for _, pt in socks}
        assert port in ports and len(ports) >= 2, socks  # the web server and ZMQ
        assert {addr for addr, _ in socks} == {"127.0.0.1"}, socks
        assert _get(line.split()[3]) == 200
        p.kill()  # SIGKILL: no chance to stop the server itself
        p.wait(timeout=10)
        deadline = time.monotonic() + 15  # safety stop, not a speed requirement
        while _alive(servers[0]) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert not _alive(servers[0]), "meshcat server outlived its parent"
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stdout.close()
        p.stderr.close()


@pytest.mark.skipif(not Path("/proc/net/tcp").is_file(), reason="needs /proc/net")
def test_view_host_opens_the_web_server_with_a_warning(tmp_path):
    p, _ = _start_view(tmp_path, "--host", "0.0.0.0")
    try:
        servers = _server_children(p.pid)
        socks = _listening([p.pid, *servers])
        assert ("0.0.0.0" in {a for a, _ in socks}) and ("127.0.0.1" in {a for a, _ in socks}), socks  # ZMQ local
        assert sum(a == "0.0.0.0" for a, _ in socks) == 1, socks
        p.send_signal(signal.SIGTERM)
        assert p.wait(timeout=20) == 0
        err = p.stderr.read()
        assert "warning" in err and "0.0.0.0" in err, err
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
        p.stdout.close()
        p.stderr.close()


# ---- figures ----------------------------------------------------------------------------
def _is_png(path: Path, min_bytes: int = 10_000, min_ink: float = 0.02) -> bool:
    """A PNG of at least ``min_bytes`` with at least ``min_ink`` of its pixels off the background colour.

    The background is the most common colour; a blank (or single-colour) figure has no ink.
    """
    import matplotlib.image as mpimg

    if path.read_bytes()[:8] != b"\x89PNG\r\n\x1a\n" or path.stat().st_size < min_bytes:
        return False
    px = mpimg.imread(path)[..., :3].reshape(-1, 3)
    _, counts = np.unique(np.round(px * 255).astype(np.uint8), axis=0, return_counts=True)
    ink = 1.0 - counts.max() / len(px)
    return ink >= min_ink


def test_png_check_fails_a_blank_figure(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(6, 4))
    blank = tmp_path / "blank.png"
    fig.savefig(blank, dpi=150)
    ax = fig.add_subplot()
    ax.plot(np.arange(50), np.sin(np.arange(50) / 5), lw=3)
    drawn = tmp_path / "drawn.png"
    fig.savefig(drawn, dpi=150)
    plt.close(fig)
    assert not _is_png(blank, min_bytes=0)
    assert _is_png(drawn, min_bytes=0)


def test_plot_routes_from_real_runs(paper, tmp_path):
    planners = ["astar", *sorted(META)]
    results = plan_routes(paper, 9, 21, planners, seed=3, show_progress=False)
    assert results["astar"].nodes == ROUTE
    out = figures.plot_routes(paper.with_blocked({3}), {n: r for n, r in results.items() if r.found},
                              tmp_path / "routes.png")
    assert _is_png(out, min_bytes=20_000)
    svg = figures.plot_routes(paper, {"astar": ROUTE}, tmp_path / "routes.svg")
    assert svg.read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["routes.png", "routes.svg"]


def test_plot_convergence(paper, tmp_path):
    histories = {}
    for name in ("aco", "fusion-aco"):
        res = plan_routes(paper, 9, 21, [name], seed=1, show_progress=False)[name]
        assert res.history, name
        histories[name] = res.history
    out = figures.plot_convergence(histories, tmp_path / "conv.png")
    assert _is_png(out)
    with pytest.raises(TrussmpError):
        figures.plot_convergence({}, tmp_path / "empty.png")


def test_plot_sweep_long_and_wide_csv(tmp_path):
    long_csv = tmp_path / "long.csv"
    lines = ["planner,alpha,beta,beta_over_alpha,mean_index,mean_length_mm,seeds"]
    for planner in ("aco", "fusion-aco"):
        for beta in (1, 2, 3, 4, 5, 6):
            lines.append(f"{planner},1.0,{beta},{beta},{500 - 10 * beta + beta**2},{5000},8")
    long_csv.write_text("\n".join(lines) + "\n", encoding="utf-8")
    rows = figures.read_sweep_csv(long_csv)
    assert len(rows) == 12 and {r["planner"] for r in rows} == {"aco", "fusion-aco"}
    wide_csv = tmp_path / "wide.csv"
    wide_csv.write_text("alpha,beta,aco_index,gsa\n1,1,5.0,4.0\n1,2,4.5,3.9\n2,2,4.4,3.8\n", encoding="utf-8")
    wide = figures.read_sweep_csv(wide_csv)
    assert {r["planner"] for r in wide} == {"aco", "gsa"} and len(wide) == 6
    assert _is_png(figures.plot_sweep(rows, tmp_path / "sweep.png"))
    assert _is_png(figures.plot_sweep(wide, tmp_path / "wide.png"))
    shipped = REPO / "benchmarks" / "results" / "seed_fig10.csv"
    assert _cli(["plot", "sweep", "--csv", str(shipped), "-o", str(tmp_path / "fig10.png")]) == 0
    assert _is_png(tmp_path / "fig10.png")
    bad = tmp_path / "bad.csv"
    bad.write_text("x,y\n1,2\n", encoding="utf-8")
    with pytest.raises(TrussmpError, match="alpha"):
        figures.read_sweep_csv(bad)


def test_plot_joints(traj_file, tmp_path):
    traj, path = traj_file
    out = figures.plot_joints(traj, tmp_path / "joints.png")
    assert _is_png(out)
    assert _cli(["plot", "joints", str(path), "-o", str(tmp_path / "j.svg")]) == 0
    svg = (tmp_path / "j.svg").read_text(encoding="utf-8")
    assert svg.lstrip().startswith("<?xml") and svg.count("<path") >= len(traj.joint_names)


def test_plot_commands_route_and_convergence(tmp_path):
    meta = sorted(META)
    assert _cli(["plot", "route", "--truss", "paper", "--start", "9", "--goal", "21",
                 "--planners", ",".join(["astar", *meta]), "--seed", "2", "-o", str(tmp_path / "r.png")]) == 0
    assert _cli(["plot", "convergence", "--truss", "paper", "--start", "9", "--goal", "21",
                 "--planners", ",".join(meta), "--iterations", "8", "--seed", "2",
                 "-o", str(tmp_path / "c.png")]) == 0
    assert _is_png(tmp_path / "r.png") and _is_png(tmp_path / "c.png")


def test_missing_matplotlib(monkeypatch, paper, tmp_path):
    for name in [m for m in sys.modules if m == "matplotlib" or m.startswith("matplotlib.")]:
        monkeypatch.delitem(sys.modules, name)
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(MissingExtraError, match=r"pip install 'trussmp\[plot\]'"):
        figures.plot_routes(paper, {"astar": ROUTE}, tmp_path / "r.png")
    code = _cli(["plot", "route", "--truss", "paper", "--start", "9", "--goal", "21", "--planners", "astar",
                 "-o", str(tmp_path / "r.png")])
    assert code == 2 and not (tmp_path / "r.png").exists()


# ---- progress ---------------------------------------------------------------------------
def test_progress_passthrough_and_tty(monkeypatch, capsys):
    assert list(progress(range(5), desc="x")) == list(range(5))  # stderr is not a TTY under pytest
    assert "x" not in capsys.readouterr().err
    assert list(progress(range(3), enabled=False)) == [0, 1, 2]
    bar = progress(total=3, enabled=False)
    bar.update(3)
    bar.close()

    class Tty:
        def isatty(self):
            return True

    monkeypatch.setattr(sys, "stderr", Tty())
    from trussmp.progress import progress_enabled

    assert progress_enabled() is True
    monkeypatch.setenv("TRUSSMP_NO_PROGRESS", "1")
    assert progress_enabled() is False
