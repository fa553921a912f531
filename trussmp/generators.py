"""Parametric trusses: the seed's triangular-prism pattern generalised, and a cubic lattice.

Both build nodes and struts by index arithmetic with numpy (no distance search), so
10^6 nodes take well under a second.
"""

from __future__ import annotations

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
