"""Octet-lattice benchmark rows by node class: how deep inside the lattice each query's nodes lie.

Run: python benchmarks/octet_classes.py families_TAG.csv [families_TAG2.csv ...]
Prints a markdown table per CSV (octet rows only): for each class of a query's deeper node
(boundary: corner, edge or face; interior at depth d m, the distance to the nearest face of the
lattice's box) the queries found / run, and each query's two classes.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from _common import RESULTS

import trussmp as tm

TRUSSES = {"octet_3x3x2": lambda: tm.octet_lattice(3, 3, 2), "octet_6x6x6": lambda: tm.octet_lattice(6, 6, 6)}


def node_class(truss: tm.Truss, node: int) -> tuple[float, str]:
    """(depth m, name): depth 0 splits into corner / edge / face by how many box faces hold the node."""
    p = truss.xyz[truss.index(node)]
    lo, hi = truss.xyz.min(axis=0), truss.xyz.max(axis=0)
    gap = np.minimum(p - lo, hi - p)
    d = float(gap.min())
    if d > 1e-9:
        return d, f"interior {d:g} m"
    on = int((gap < 1e-9).sum())
    return 0.0, {3: "corner", 2: "edge", 1: "face"}[on]


def table(path: Path) -> str:
    with path.open(newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["truss"] in TRUSSES]
    out = [f"### {path.name}", "", "| deeper node of the query | found / queries |", "|---|---|"]
    by: dict[tuple[float, str], list[bool]] = {}
    lines = []
    cache: dict[str, tm.Truss] = {}
    for r in rows:
        t = cache.setdefault(r["truss"], TRUSSES[r["truss"]]())
        a, b = node_class(t, int(r["start"])), node_class(t, int(r["goal"]))
        deeper = max(a, b)
        by.setdefault((r["truss"], *deeper), []).append(r["status"] == "FOUND")
        lines.append(f"| {r['truss']} | {r['pair']} | {r['start']} ({a[1]}) -> {r['goal']} ({b[1]}) | {r['status']} |")
    for (name, _d, cls), ok in sorted(by.items()):
        out.append(f"| {name}: {cls} | {sum(ok)} / {len(ok)} |")
    return "\n".join([*out, "", "| truss | pair | start -> goal (class) | status |", "|---|---|---|---|", *lines, ""])


def main() -> None:
    for name in sys.argv[1:]:
        p = Path(name)
        print(table(p if p.exists() else RESULTS / name))


if __name__ == "__main__":
    main()
