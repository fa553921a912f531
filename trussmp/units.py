"""Length units of the file formats: the table of units and the exact metre -> file conversion."""

from __future__ import annotations

import numpy as np

#: file units per metre (truss, obstacle and robot files)
UNITS: dict[str, float] = {"m": 1.0, "mm": 1000.0}


def to_file_units(values_m: np.ndarray, per_m: float) -> np.ndarray:
    """Metres -> file units such that ``result / per_m`` gives back ``values_m`` bit for bit.

    The loader divides by ``per_m`` (correctly rounded); a plain multiplication can be
    one ulp off, so nudge the few values that do not invert. Every value the loader
    produced inverts exactly, so saving in the file's own units round-trips; a value
    with no exact inverse (about 2 % of arbitrary metre values in mm) keeps the
    nearest one, at most an ulp away.
    """
    m = np.asarray(values_m, dtype=float)
    if per_m == 1.0:
        return m.copy()
    v = m * per_m
    bad = v / per_m != m
    for _ in range(4):
        if not bad.any():
            break
        up = np.nextafter(v, np.inf)
        down = np.nextafter(v, -np.inf)
        ok_up = bad & (up / per_m == m)
        ok_down = bad & ~ok_up & (down / per_m == m)
        v = np.where(ok_up, up, np.where(ok_down, down, v))
        bad = v / per_m != m
        # widen the search for the rest
        v = np.where(bad, np.where(v / per_m < m, up, down), v)
        bad = v / per_m != m
    return v


__all__ = ["UNITS", "to_file_units"]
