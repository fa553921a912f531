"""The package's shape: no import cycle, a lazy top level, a public API that lists itself."""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import trussmp

ROOT = Path(trussmp.__file__).resolve().parent
#: the longest a module of trussmp may grow (lines) before it is split by what it holds
MAX_LINES = 600


def _modules() -> dict[str, tuple[Path, bool]]:
    mods = {}
    for path in sorted(ROOT.rglob("*.py")):
        parts = list(path.relative_to(ROOT.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        mods[".".join(parts[:-1] if is_pkg else parts)] = (path, is_pkg)
    return mods


def _targets(module: str, is_pkg: bool, node: ast.Import | ast.ImportFrom, known: set[str]) -> set[str]:
    """Modules of trussmp that one import statement names (``from .a import b`` names a, and a.b if a module)."""
    if isinstance(node, ast.Import):
        names = [a.name for a in node.names]
    else:
        if node.level:
            base = module.split(".")[: None if is_pkg else -1]
            base = base[: len(base) - node.level + 1]
            src = ".".join([*base, node.module] if node.module else base)
        else:
            src = node.module or ""
        names = [src, *(f"{src}.{a.name}" for a in node.names)]
    return {n for n in names if n in known} - {module}


def import_graph() -> dict[str, set[str]]:
    """module -> modules of trussmp it imports, counting module-level AND function-level imports.

    Function-level (lazy) imports count too: an import deferred into a function is still
    a dependency, and a cycle through one is a cycle of ideas. None is exempt; the
    command line's lazy imports point down (cli -> viz.cli -> the library) and never back.
    Imports under ``if TYPE_CHECKING:`` are left out: they never run, and an annotation may
    name a class of a module that imports this one.
    """
    mods = _modules()
    known = set(mods)
    graph: dict[str, set[str]] = {}
    for name, (path, is_pkg) in mods.items():
        tree = ast.parse(path.read_text(), str(path))
        typing_only = {id(n) for blk in ast.walk(tree) if isinstance(blk, ast.If) and _is_type_checking(blk.test)
                       for stmt in blk.body for n in ast.walk(stmt)}
        edges: set[str] = set()
        for node in ast.walk(tree):
            if isinstance(node, (ast.Import, ast.ImportFrom)) and id(node) not in typing_only:
                edges |= _targets(name, is_pkg, node, known)
        graph[name] = edges
    return graph


def _is_type_checking(test: ast.expr) -> bool:
    return (isinstance(test, ast.Name) and test.id == "TYPE_CHECKING") or (
        isinstance(test, ast.Attribute) and test.attr == "TYPE_CHECKING")


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    """One cycle of ``graph`` as a list of nodes (first == last), or None."""
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(v: str) -> list[str] | None:
        state[v] = 1
        stack.append(v)
        for w in sorted(graph[v]):
            if state.get(w) == 1:
                return [*stack[stack.index(w):], w]
            if w not in state and (found := visit(w)):
                return found
        stack.pop()
        state[v] = 2
        return None

    for v in sorted(graph):
        if v not in state and (found := visit(v)):
            return found
    return None


def test_cycle_finder_finds_a_planted_cycle():
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": set()}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_graph_sees_relative_and_function_level_imports():
    graph = import_graph()
    assert "trussmp.units" in graph["trussmp.truss"]  # module level, relative
    assert "trussmp.viz.cli" in graph["trussmp.cli"]  # function level
    assert "trussmp.routing.base" in graph["trussmp.routing.aco"]
    assert "trussmp.motion" not in graph["trussmp"]  # imported only under TYPE_CHECKING


def test_import_graph_has_no_cycle():
    cycle = find_cycle(import_graph())
    assert cycle is None, " -> ".join(cycle or [])


#: modules over MAX_LINES still to be split, each with the length it may not exceed meanwhile
TO_SPLIT: dict[str, int] = {}


def test_no_module_is_too_long():
    long = {str(p.relative_to(ROOT)): n for p, _ in _modules().values()
            if (n := len(p.read_text().splitlines())) > MAX_LINES}
    grown = {k: n for k, n in long.items() if n > TO_SPLIT.get(k, MAX_LINES)}
    assert not grown, grown
    assert set(TO_SPLIT) <= set(long), f"split already, drop from TO_SPLIT: {set(TO_SPLIT) - set(long)}"


def test_import_trussmp_is_light():
    code = ("import sys, trussmp; heavy = [m for m in ('numpy', 'scipy', 'ompl', 'pinocchio', 'fcl', 'trimesh') "
            "if m in sys.modules]; print(','.join(heavy))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""


def test_dir_lists_the_lazy_names():
    names = dir(trussmp)
    assert "plan_motion" in names and "FusionOptions" in names and "TrussmpError" in names
    assert names == sorted(names)
    assert set(trussmp.__all__) <= set(names)


@pytest.mark.parametrize("name", sorted(trussmp._LAZY))
def test_every_lazy_name_resolves(name):
    value = getattr(trussmp, name)
    assert value is not None
    assert name in dir(trussmp)


def test_unknown_name_is_an_attribute_error():
    with pytest.raises(AttributeError, match="no_such_thing"):
        trussmp.no_such_thing  # noqa: B018


def test_one_status_enum():
    assert trussmp.MotionStatus is trussmp.Status
    assert {s.value for s in trussmp.Status} == {"FOUND", "NO_ROUTE", "NO_MOTION", "TIME_LIMIT"}


def test_options_and_results_are_public():
    from trussmp.routing import PLANNERS

    for info in PLANNERS.values():
        assert getattr(trussmp, info.options.__name__) is info.options



def test_library_calls_register_no_exit_handler():
    """A motion plan (OMPL swings) leaves the process's exit handlers and stderr alone; the command silences
    OMPL's exit report itself."""
    code = ("import atexit, logging, ompl.base, ompl.geometric, ompl.util, numpy, scipy, fcl, coal, pinocchio\n"
            "import trimesh, toppra, yaml, trussmp as tm\n"
            "n = atexit._ncallbacks()\n"
            "p = tm.plan_motion(tm.load_truss('paper'), 9, 16)\n"
            "assert p.found, p.message\n"
            "print(atexit._ncallbacks() - n)\n"
            "import trussmp.cli as cli\n"
            "cli.main(['route', '--truss', 'paper', '--start', '9', '--goal', '16', '--json'])\n"
            "print(cli._quiet_exit in cli._EXIT_HANDLERS)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    lines = out.stdout.strip().splitlines()
    assert lines[0] == "0"  # the library registered nothing (the heavy imports above are done before counting)
    assert lines[-1] == "True"  # the command did


def test_type_checkers_see_every_lazy_name():
    """The ``if TYPE_CHECKING:`` imports of the package name exactly the lazy names, from the same modules."""
    tree = ast.parse((ROOT / "__init__.py").read_text())
    block = next(n for n in tree.body if isinstance(n, ast.If) and getattr(n.test, "id", "") == "TYPE_CHECKING")
    seen = {a.name: "trussmp" + "." * (n.level > 0) + (n.module or "")
            for n in block.body if isinstance(n, ast.ImportFrom) for a in n.names}
    assert seen == trussmp._LAZY


def test_toppra_loads_without_pyplot_and_still_plots():
    code = ("import sys; from trussmp.motion._toppra import import_toppra; t = import_toppra(); "
            "import toppra.algorithm.algorithm as a; print('matplotlib' in sys.modules, t.algorithm.TOPPRA.__name__); "
            "import matplotlib; matplotlib.use('Agg'); import matplotlib.pyplot as plt; print(a.plt.plot is plt.plot)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == ["False", "TOPPRA", "True"]
