"""Figures of the seed paper with matplotlib (the ``plot`` extra), written as PNG or SVG.

* :func:`plot_routes`: the truss in 3-D with the routes of several planners (Fig. 11).
* :func:`plot_convergence`: best and mean cost per iteration (Fig. 12).
* :func:`plot_sweep`: path evaluation index against beta/alpha (Fig. 10).
* :func:`plot_joints`: joint angle, velocity and acceleration over time (Figs. 19-22).

matplotlib is imported lazily and never through pyplot: figures render on the Agg
canvas and are written atomically (temporary file in the same folder, then rename).
"""

from __future__ import annotations

import csv
import logging
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import MissingExtraError, OptionError, TrussmpError
from ..files import atomic_write
from ..truss import Truss
from .scene import ROUTE_COLORS, normalize_routes

log = logging.getLogger(__name__)

FORMATS = {".png": "png", ".svg": "svg"}


def _figure(figsize: tuple[float, float]) -> Any:
    """A new matplotlib Figure on an Agg canvas; :class:`MissingExtraError` without matplotlib."""
    try:
        import matplotlib  # noqa: F401
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise MissingExtraError("matplotlib is missing: pip install 'trussmp[plot]'") from None
    fig = Figure(figsize=figsize, dpi=110)
    FigureCanvasAgg(fig)
    return fig


def _format(path: Path) -> str:
    fmt = FORMATS.get(path.suffix.lower())
    if fmt is None:
        raise OptionError(f"{path}: unknown figure format {path.suffix!r} (use .png or .svg)")
    return fmt


def save_figure(fig: Any, path: str | os.PathLike) -> Path:
    """Write ``fig`` to ``path`` (format from the extension) atomically."""
    path = Path(path)
    fmt = _format(path)
    atomic_write(path, lambda fh: fig.savefig(fh, format=fmt, bbox_inches="tight"))
    log.info("wrote %s", path)
    return path


def _hex(c: int) -> str:
    return f"#{c:06x}"


# ---- Fig. 11 ----------------------------------------------------------------------------
def _box_edges(ob: Any) -> np.ndarray:
    s = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (-0.5, 0.5)]) * ob.size
    c = s @ ob.rotation.T + ob.center
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8) if bin(i ^ j).count("1") == 1]
    return np.array([[c[i], c[j]] for i, j in pairs])


def plot_routes(truss: Truss, routes: Mapping[str, Any] | Sequence[int], path: str | os.PathLike,
                title: str | None = None, labels: bool | None = None) -> Path:
    """3-D view of the truss with each planner's route in its own colour (seed Fig. 11).

    ``routes``: ``{planner: node ids or RouteResult}`` (or one route). Legend entries give
    each route's length in mm. ``labels``: node ids next to nodes (default: up to 60 nodes).
    """
    route_map = normalize_routes(routes)
    fig = _figure((8.0, 6.5))
    from mpl_toolkits.mplot3d.art3d import Line3DCollection

    ax = fig.add_subplot(projection="3d")
    xyz = truss.xyz
    idx = truss.strut_indices
    if len(idx):
        ax.add_collection3d(Line3DCollection(xyz[idx], colors="0.6", linewidths=0.8))
    blocked = truss.blocked_mask
    ax.scatter(*xyz[~blocked].T, s=12, c="0.35", depthshade=False)
    if blocked.any():
        ax.scatter(*xyz[blocked].T, s=40, c="red", marker="x", depthshade=False, label="blocked")
    for ob in truss.obstacles:
        if ob.kind == "box":
            ax.add_collection3d(Line3DCollection(_box_edges(ob), colors="tab:purple", linewidths=1.0))
        else:
            lo, hi = ob.aabb()
            ax.scatter(*((lo + hi) / 2), s=80, c="tab:purple", alpha=0.5, marker="o")
    if labels is None:
        labels = truss.n_nodes <= 60
    if labels:
        for nid, p in zip(truss.node_ids, xyz):
            ax.text(*p, f" {nid}", fontsize=7, color="0.25")
    for k, (name, nodes) in enumerate(route_map.items()):
        if not nodes:
            continue
        pts = xyz[truss.indices(nodes)]
        length = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()) * 1000
        ax.plot(*pts.T, color=_hex(ROUTE_COLORS[k % len(ROUTE_COLORS)]), linewidth=3.0 - 0.4 * min(k, 4),
                marker="o", markersize=4, label=f"{name}: {' -> '.join(map(str, nodes))} ({length:.1f} mm)")
    first = next((v for v in route_map.values() if v), None)
    if first:
        s, g = xyz[truss.index(first[0])], xyz[truss.index(first[-1])]
        ax.scatter(*s, s=90, c="tab:green", marker="^", depthshade=False, label=f"start {first[0]}")
        ax.scatter(*g, s=110, c="gold", marker="*", edgecolors="k", depthshade=False, label=f"goal {first[-1]}")
    lo, hi = truss.bounds()
    span = np.maximum(hi - lo, 1e-3)
    pad = 0.05 * span.max()
    ax.set_xlim(lo[0] - pad, hi[0] + pad)
    ax.set_ylim(lo[1] - pad, hi[1] + pad)
    ax.set_zlim(lo[2] - pad, hi[2] + pad)
    ax.set_box_aspect(tuple(span + 2 * pad))
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_zlabel("z (m)")
    ax.set_title(title or f"routes on truss {truss.name}")
    ax.legend(loc="upper left", fontsize=7, bbox_to_anchor=(0.0, 1.0))
    return save_figure(fig, path)


# ---- Fig. 12 ----------------------------------------------------------------------------
def plot_convergence(histories: Mapping[str, Sequence[Mapping[str, float]]], path: str | os.PathLike,
                     title: str | None = None, ylabel: str = "route cost (m for length)", scale: float = 1.0) -> Path:
    """Best (solid) and mean (dashed) cost per iteration for each planner (seed Fig. 12).

    Each history is a list of ``{"iteration", "best_cost", "mean_cost", "best_so_far"}``
    (as in ``RouteResult.history``); costs are multiplied by ``scale``. The best-so-far
    curve is drawn thin where it differs from the iteration's best.
    """
    if not histories or not any(histories.values()):
        raise TrussmpError("plot_convergence: no iteration history to plot")
    fig = _figure((7.5, 4.5))
    ax = fig.add_subplot()
    for k, (name, hist) in enumerate(histories.items()):
        if not hist:
            continue
        color = _hex(ROUTE_COLORS[k % len(ROUTE_COLORS)])
        it = np.array([h.get("iteration", i + 1) for i, h in enumerate(hist)], dtype=float)
        best = np.array([h.get("best_cost", math.nan) for h in hist], dtype=float) * scale
        mean = np.array([h.get("mean_cost", math.nan) for h in hist], dtype=float) * scale
        ax.plot(it, best, color=color, linewidth=2.0, label=f"{name} best")
        ax.plot(it, mean, color=color, linewidth=1.4, linestyle="--", label=f"{name} mean")
        if all("best_so_far" in h for h in hist):
            bsf = np.array([h["best_so_far"] for h in hist], dtype=float) * scale
            if not np.allclose(bsf, best, equal_nan=True):
                ax.plot(it, bsf, color=color, linewidth=0.9, linestyle=":", label=f"{name} best so far")
    ax.set_xlabel("iteration")
    ax.set_ylabel(ylabel)
    ax.grid(True, alpha=0.3)
    ax.set_title(title or "convergence")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


# ---- Fig. 10 ----------------------------------------------------------------------------
INDEX_COLUMNS = ("index", "mean_index", "path_index", "evaluation_index", "i")
SKIP_COLUMNS = {"alpha", "beta", "beta_over_alpha", "ratio", "planner", "seed", "seeds", "n", "runs"}


def read_sweep_csv(path: str | os.PathLike) -> list[dict[str, Any]]:
    """Rows ``{"planner", "alpha", "beta", "index"}`` from a beta/alpha sweep CSV.

    Accepted layouts (header names are case-insensitive):

    * long: ``alpha``, ``beta`` (or ``beta_over_alpha`` with ``alpha``), an index column
      named ``index``, ``mean_index``, ``path_index`` or ``evaluation_index``, and an
      optional ``planner`` column (missing -> one series named ``"index"``);
    * wide: ``alpha``, ``beta`` and one numeric column per planner, named ``<planner>``
      or ``<planner>_index`` (other columns such as ``seeds`` are ignored).
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise TrussmpError(f"{p}: cannot read sweep CSV: {exc.strerror or exc}") from None
    reader = csv.DictReader(text.splitlines())
    if reader.fieldnames is None:
        raise TrussmpError(f"{p}: empty sweep CSV")
    cols = {c.strip().lower(): c for c in reader.fieldnames if c}
    if "alpha" not in cols or not ({"beta", "beta_over_alpha"} & cols.keys()):
        raise TrussmpError(f"{p}: sweep CSV needs columns alpha and beta (or beta_over_alpha); "
                           f"found {', '.join(reader.fieldnames)}")
    index_col = next((cols[c] for c in INDEX_COLUMNS if c in cols), None)
    wide = [] if index_col else [c for lc, c in cols.items() if lc not in SKIP_COLUMNS and not lc.endswith("_mm")
                                 and not lc.startswith("mean_length")]
    if index_col is None and not wide:
        raise TrussmpError(f"{p}: no index column (expected one of {', '.join(INDEX_COLUMNS)} or one per planner)")
    rows: list[dict[str, Any]] = []
    for line, r in enumerate(reader, start=2):
        try:
            alpha = float(r[cols["alpha"]])
            beta = float(r[cols["beta"]]) if "beta" in cols else alpha * float(r[cols["beta_over_alpha"]])
            if index_col:
                planner = r[cols["planner"]].strip() if "planner" in cols else "index"
                rows.append({"planner": planner, "alpha": alpha, "beta": beta, "index": float(r[index_col])})
            else:
                for c in wide:
                    v = (r.get(c) or "").strip()
                    if v:
                        name = c.strip()
                        name = name[: -len("_index")] if name.lower().endswith("_index") else name
                        rows.append({"planner": name, "alpha": alpha, "beta": beta, "index": float(v)})
        except (TypeError, ValueError, KeyError):
            raise TrussmpError(f"{p}: line {line}: expected numbers in alpha, beta and index columns") from None
    if not rows:
        raise TrussmpError(f"{p}: sweep CSV has no data rows")
    return rows


def plot_sweep(rows: Iterable[Mapping[str, Any]], path: str | os.PathLike, title: str | None = None) -> Path:
    """Path evaluation index against beta/alpha, one line per planner (seed Fig. 10).

    ``rows``: dicts with ``alpha``, ``beta``, ``index`` and optionally ``planner``; rows
    with the same planner and ratio are averaged. The best ratio of each line is marked.
    """
    series: dict[str, dict[float, list[float]]] = {}
    for r in rows:
        try:
            ratio = round(float(r["beta"]) / float(r["alpha"]), 9)
            value = float(r["index"])
        except (KeyError, TypeError, ValueError, ZeroDivisionError):
            raise TrussmpError(f"plot_sweep: row {dict(r)!r}: needs numeric alpha (non-zero), beta and index") from None
        series.setdefault(str(r.get("planner", "index")), {}).setdefault(ratio, []).append(value)
    if not series:
        raise TrussmpError("plot_sweep: no rows to plot")
    fig = _figure((7.0, 4.5))
    ax = fig.add_subplot()
    for k, (name, by_ratio) in enumerate(series.items()):
        x = np.array(sorted(by_ratio))
        y = np.array([np.mean(by_ratio[v]) for v in x])
        color = _hex(ROUTE_COLORS[k % len(ROUTE_COLORS)])
        ax.plot(x, y, color=color, marker="o", markersize=4, linewidth=1.6, label=name)
        b = int(np.nanargmin(y))
        ax.scatter([x[b]], [y[b]], s=90, facecolors="none", edgecolors=color, linewidths=1.8)
        ax.annotate(f"min {y[b]:.4g} at {x[b]:g}", (x[b], y[b]), textcoords="offset points", xytext=(6, 8),
                    fontsize=7, color=color)
    ax.set_xlabel("beta / alpha")
    ax.set_ylabel("path evaluation index I (Eq. 20)")
    ax.grid(True, alpha=0.3)
    ax.set_title(title or "parameter sweep")
    ax.legend(fontsize=8)
    return save_figure(fig, path)


# ---- Figs. 19-22 ------------------------------------------------------------------------
def _derivative(t: np.ndarray, y: np.ndarray) -> np.ndarray:
    """dy/dt at every sample; repeated times (stance switches) share one value."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    ut, first = np.unique(t, return_index=True)
    if len(ut) < 2:
        return np.zeros_like(y)
    last = np.r_[first[1:] - 1, len(t) - 1]
    d = np.gradient(y[last], ut, axis=0)
    return d[np.searchsorted(ut, t)]


def plot_joints(trajectory: Any, path: str | os.PathLike, title: str | None = None, degrees: bool = True) -> Path:
    """Joint angle, velocity and acceleration over time, one line per joint (seed Figs. 19-22).

    Derivatives are finite differences of the samples; swings are shaded and labelled.
    """
    t = np.asarray(trajectory.t, dtype=float)
    q = np.asarray(trajectory.q, dtype=float)
    if len(t) == 0:
        raise TrussmpError("plot_joints: the trajectory has no samples")
    v = _derivative(t, q)
    a = _derivative(t, v)
    for d in (v, a):  # finite-difference round-off of exactly linear motion
        d[np.abs(d) < 1e-9 * max(1.0, float(np.abs(d).max(initial=0.0)))] = 0.0
    f = np.degrees(1.0) if degrees else 1.0
    unit = "deg" if degrees else "rad"
    fig = _figure((8.0, 7.5))
    axes = fig.subplots(3, 1, sharex=True)
    data = ((q, f"angle ({unit})"), (v, f"velocity ({unit}/s)"), (a, f"acceleration ({unit}/s²)"))
    for ax, (vals, label) in zip(axes, data):
        for j, name in enumerate(trajectory.joint_names):
            ax.plot(t, vals[:, j] * f, linewidth=1.3, label=name)
        for k, sw in enumerate(trajectory.swings):
            try:
                t0, t1 = float(sw["t_start"]), float(sw["t_end"])
            except (KeyError, TypeError, ValueError):
                continue
            ax.axvspan(t0, t1, color="0.5" if k % 2 else "0.7", alpha=0.15, linewidth=0)
            if ax is axes[0]:
                target = sw.get("to_node")
                ax.text((t0 + t1) / 2, 1.0, f"swing {sw.get('index', k + 1)}" + (f" -> {target}" if target else ""),
                        transform=ax.get_xaxis_transform(), ha="center", va="bottom", fontsize=7, color="0.3")
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize=7, ncol=min(len(trajectory.joint_names), 6), loc="upper right")
    axes[-1].set_xlabel("time (s)")
    route = getattr(trajectory, "route", None)
    fig.suptitle(title or ("joint motion" + (f", route {' -> '.join(map(str, route))}" if route else "")))
    return save_figure(fig, path)
