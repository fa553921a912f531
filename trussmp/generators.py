"""Parametric trusses: the seed's triangular-prism pattern generalised, and other families.

Cubic and octet lattices, masts (towers) and curved ring segments. All build nodes and
struts by index arithmetic with numpy (no distance search), so 10^6 nodes take well
under a second.
"""

from __future__ import annotations

import inspect
import math
from collections.abc import Callable, Mapping

import numpy as np

from .errors import TrussmpError
from .truss import DEFAULT_NODE_RADIUS, DEFAULT_STRUT_RADIUS, Truss

#: bay lengths of the seed's truss (Table 1), metres
PAPER_BAY_X = 0.99144
PAPER_BAY_Y = 0.99521
PAPER_HEIGHT = 0.49961


def _check_count(value: int, name: str, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < minimum:
        raise TrussmpError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_length(value: float, name: str) -> float:
    if not np.isfinite(value) or value <= 0:
        raise TrussmpError(f"{name}: expected a positive length, got {value!r}")
    return float(value)


def triangular_prism(
    bays_x: int = 2,
    bays_y: int = 3,
    levels: int = 2,
    bay_x: float = PAPER_BAY_X,
    bay_y: float = PAPER_BAY_Y,
    height: float = PAPER_HEIGHT,
    name: str | None = None,
) -> Truss:
    """Triangular-prism truss: ``levels`` node levels of (bays_x+1) x (bays_y+1) nodes.

    Level k sits at z = k * height, its rows shifted by half a bay along y on odd
    levels, as in the seed's Table 1 (``triangular_prism(2, 3, 2)`` is the paper
    truss up to node numbering). Struts are the prism group's members: chords along
    x and y within a level and the web diagonals in x = const planes between levels.
    Node ids are 1..n, x fastest, then y, then level.
    """
    bays_x = _check_count(bays_x, "bays_x", 0)
    bays_y = _check_count(bays_y, "bays_y", 0)
    levels = _check_count(levels, "levels", 1)
    bay_x, bay_y, height = (_check_length(v, k) for v, k in ((bay_x, "bay_x"), (bay_y, "bay_y"), (height, "height")))
    nx, ny = bays_x + 1, bays_y + 1
    n = nx * ny * levels
    idx = np.arange(n, dtype=np.int64)
    i = idx % nx
    j = (idx // nx) % ny
    k = idx // (nx * ny)
    xyz = np.column_stack([i * bay_x, (j + 0.5 * (k % 2)) * bay_y, k * height])
    grid = idx.reshape(levels, ny, nx)
    parts = [
        np.column_stack([grid[:, :, :-1].ravel(), grid[:, :, 1:].ravel()]),  # chords along x
        np.column_stack([grid[:, :-1, :].ravel(), grid[:, 1:, :].ravel()]),  # chords along y
    ]
    for lv in range(levels - 1):
        lo, hi = grid[lv], grid[lv + 1]
        parts.append(np.column_stack([lo.ravel(), hi.ravel()]))  # web, same row index
        if lv % 2 == 0:  # upper rows sit at +half bay: web to the next lower row
            parts.append(np.column_stack([lo[1:].ravel(), hi[:-1].ravel()]))
        else:  # lower rows sit at +half bay: web to the next upper row
            parts.append(np.column_stack([lo[:-1].ravel(), hi[1:].ravel()]))
    struts = np.concatenate(parts) + 1
    return Truss(idx + 1, xyz, struts, DEFAULT_NODE_RADIUS, DEFAULT_STRUT_RADIUS,
                 name=name or f"prism_{bays_x}x{bays_y}x{levels}", units="m")


def cubic_lattice(nx: int, ny: int, nz: int, spacing: float = 1.0, name: str | None = None) -> Truss:
    """Cubic lattice of nx x ny x nz nodes ``spacing`` apart with struts along the three axes."""
    nx, ny, nz = (_check_count(v, k, 1) for v, k in ((nx, "nx"), (ny, "ny"), (nz, "nz")))
    spacing = _check_length(spacing, "spacing")
    n = nx * ny * nz
    idx = np.arange(n, dtype=np.int64)
    xyz = np.column_stack([idx % nx, (idx // nx) % ny, idx // (nx * ny)]).astype(float) * spacing
    g = idx.reshape(nz, ny, nx)
    struts = np.concatenate([
        np.column_stack([g[:, :, :-1].ravel(), g[:, :, 1:].ravel()]),
        np.column_stack([g[:, :-1, :].ravel(), g[:, 1:, :].ravel()]),
        np.column_stack([g[:-1].ravel(), g[1:].ravel()]),
    ]) + 1
    return Truss(idx + 1, xyz, struts, DEFAULT_NODE_RADIUS, DEFAULT_STRUT_RADIUS,
                 name=name or f"cubic_{nx}x{ny}x{nz}", units="m")


def octet_lattice(nx: int, ny: int, nz: int, spacing: float = 1.0, name: str | None = None) -> Truss:
    """Octet truss: face-centred cubic nodes of nx x ny x nz cubic cells, struts between nearest neighbours.

    Nodes are the cells' corners and face centres (``spacing`` is the cube edge); every
    node is joined to its nearest neighbours, ``spacing / sqrt(2)`` away (up to 12 in the
    interior: the octet truss of digital-material assembly). Node ids are 1..n in order
    of (z, y, x) on the half-spacing grid, x fastest.
    """
    nx, ny, nz = (_check_count(v, k, 1) for v, k in ((nx, "nx"), (ny, "ny"), (nz, "nz")))
    spacing = _check_length(spacing, "spacing")
    gx, gy, gz = 2 * nx + 1, 2 * ny + 1, 2 * nz + 1  # half-spacing grid
    cell = np.arange(gx * gy * gz, dtype=np.int64)
    i, j, k = cell % gx, (cell // gx) % gy, cell // (gx * gy)
    keep = (i + j + k) % 2 == 0  # FCC: even coordinate sum on the half grid
    lookup = np.full(gx * gy * gz, -1, dtype=np.int64)
    lookup[keep] = np.arange(int(keep.sum()))
    i, j, k = i[keep], j[keep], k[keep]
    xyz = np.column_stack([i, j, k]).astype(float) * (spacing / 2.0)
    parts = []
    for di, dj, dk in ((1, 1, 0), (1, -1, 0), (1, 0, 1), (1, 0, -1), (0, 1, 1), (0, 1, -1)):
        a, b, c = i + di, j + dj, k + dk
        ok = (a >= 0) & (a < gx) & (b >= 0) & (b < gy) & (c >= 0) & (c < gz)
        src = lookup[(k * gy + j) * gx + i][ok]
        dst = lookup[(c[ok] * gy + b[ok]) * gx + a[ok]]
        parts.append(np.column_stack([src, dst]))
    n = len(xyz)
    struts = np.concatenate(parts) + 1
    return Truss(np.arange(1, n + 1), xyz, struts, DEFAULT_NODE_RADIUS, DEFAULT_STRUT_RADIUS,
                 name=name or f"octet_{nx}x{ny}x{nz}", units="m")


def mast(levels: int, sides: int = 4, width: float = 1.0, level_height: float = 1.0, name: str | None = None) -> Truss:
    """Lattice mast: ``levels`` node levels of a regular ``sides``-gon (3 or 4) with verticals and diagonals.

    Each level is a horizontal polygon of side ``width`` centred on the z axis, levels
    ``level_height`` apart. Struts: the polygon's sides (horizontals), the verticals, and
    one diagonal per face and bay, alternating direction from bay to bay (a zig-zag, as
    on a guyed mast). Node ids are 1..n, around the polygon first, then up.
    """
    levels = _check_count(levels, "levels", 2)
    sides = _check_count(sides, "sides", 3)
    if sides not in (3, 4):
        raise TrussmpError(f"sides: expected 3 (triangular) or 4 (square), got {sides!r}")
    width = _check_length(width, "width")
    level_height = _check_length(level_height, "level_height")
    r = width / (2.0 * math.sin(math.pi / sides))
    ang = 2.0 * math.pi * np.arange(sides) / sides + (math.pi / 4 if sides == 4 else 0.0)
    n = sides * levels
    idx = np.arange(n, dtype=np.int64)
    s, lv = idx % sides, idx // sides
    xyz = np.column_stack([r * np.cos(ang[s]), r * np.sin(ang[s]), lv * level_height])
    g = idx.reshape(levels, sides)
    nxt = np.roll(g, -1, axis=1)
    up_even = np.arange(levels - 1) % 2 == 0
    lo, hi, lo_n, hi_n = g[:-1], g[1:], nxt[:-1], nxt[1:]
    diag = np.where(up_even[:, None, None], np.stack([lo, hi_n], -1), np.stack([lo_n, hi], -1))
    struts = np.concatenate([
        np.column_stack([g.ravel(), nxt.ravel()]),  # horizontals
        np.column_stack([lo.ravel(), hi.ravel()]),  # verticals
        diag.reshape(-1, 2),  # face diagonals
    ]) + 1
    return Truss(idx + 1, xyz, struts, DEFAULT_NODE_RADIUS, DEFAULT_STRUT_RADIUS,
                 name=name or f"mast{sides}_{levels}", units="m")


def ring_segment(bays: int, radius: float = 10.0, angle_deg: float = 30.0, width: float = 1.0,
                 name: str | None = None) -> Truss:
    """Curved triangular-prism truss along an arc: a segment of a station's ring.

    ``bays + 1`` cross-sections sit at equal angles along an arc of ``angle_deg`` (in
    (0, 360)) about the z axis, starting on +x. Each section is an equilateral triangle
    of side ``width`` in its radial plane: two nodes at radius ``radius -/+ width/2`` in
    z = 0 and one at ``radius``, z = width * sqrt(3)/2. Struts: the section triangles,
    the three chords between consecutive sections, and one diagonal per side face and
    bay, alternating direction. Node ids are 1..n, section by section (inner, outer, top).
    """
    bays = _check_count(bays, "bays", 1)
    radius = _check_length(radius, "radius")
    width = _check_length(width, "width")
    if not (np.isfinite(angle_deg) and 0 < angle_deg < 360):
        raise TrussmpError(f"angle_deg: expected an angle in (0, 360) deg, got {angle_deg!r}")
    if radius <= width / 2:
        raise TrussmpError(f"radius: must exceed width / 2 = {width / 2:g} m, got {radius!r}")
    th = np.radians(float(angle_deg)) * np.arange(bays + 1) / bays
    rr = np.array([radius - width / 2, radius + width / 2, radius])
    zz = np.array([0.0, 0.0, width * math.sqrt(3.0) / 2.0])
    n = 3 * (bays + 1)
    idx = np.arange(n, dtype=np.int64)
    s, c = idx // 3, idx % 3
    xyz = np.column_stack([rr[c] * np.cos(th[s]), rr[c] * np.sin(th[s]), zz[c]])
    g = idx.reshape(bays + 1, 3)
    nxt = np.roll(g, -1, axis=1)
    even = np.arange(bays) % 2 == 0
    lo, hi, lo_n, hi_n = g[:-1], g[1:], nxt[:-1], nxt[1:]
    diag = np.where(even[:, None, None], np.stack([lo, hi_n], -1), np.stack([lo_n, hi], -1))
    struts = np.concatenate([
        np.column_stack([g.ravel(), nxt.ravel()]),  # section triangles
        np.column_stack([lo.ravel(), hi.ravel()]),  # chords along the arc
        diag.reshape(-1, 2),  # side-face diagonals
    ]) + 1
    return Truss(idx + 1, xyz, struts, DEFAULT_NODE_RADIUS, DEFAULT_STRUT_RADIUS,
                 name=name or f"ring_{bays}_r{radius:g}", units="m")


#: generator functions by family name (``trussmp truss generate FAMILY``)
FAMILIES: dict[str, Callable[..., Truss]] = {
    "triangular_prism": triangular_prism, "cubic_lattice": cubic_lattice, "octet_lattice": octet_lattice,
    "mast": mast, "ring_segment": ring_segment}


def generate(family: str, params: Mapping[str, str | int | float] | None = None) -> Truss:
    """Build a truss of ``family`` from ``params``; string values are converted by the parameter's type."""
    if family not in FAMILIES:
        raise TrussmpError(f"family: unknown {family[:40]!r} (known: {', '.join(FAMILIES)})")
    fn = FAMILIES[family]
    sig = inspect.signature(fn)
    kwargs: dict[str, object] = {}
    for key, value in (params or {}).items():
        if key not in sig.parameters:
            raise TrussmpError(f"{family}: no parameter {key[:40]!r} (known: {', '.join(sig.parameters)})")
        default = sig.parameters[key].default
        ann = str(sig.parameters[key].annotation)
        if isinstance(value, str) and key != "name":
            text = value
            try:
                value = int(text) if ann == "int" or (default is not inspect.Parameter.empty
                                                      and isinstance(default, int)) else float(text)
            except ValueError:
                raise TrussmpError(f"{key}: expected a number, got {text[:40]!r}") from None
        kwargs[key] = value
    missing = [k for k, p in sig.parameters.items() if p.default is inspect.Parameter.empty and k not in kwargs]
    if missing:
        raise TrussmpError(f"{family}: missing parameter(s) {', '.join(missing)}")
    return fn(**kwargs)
