"""Import TOPP-RA without loading matplotlib.pyplot.

toppra imports ``matplotlib.pyplot`` at module level for its plotting helpers only;
pyplot's import (backend selection, font cache) is most of toppra's import time.
While toppra is imported, ``matplotlib`` and ``matplotlib.pyplot`` are stood in for
by placeholders that import the real module on first attribute access, so toppra's
plotting still works; the placeholders leave ``sys.modules`` right after, and any
other ``import matplotlib`` gets the real package.
"""

from __future__ import annotations

import importlib
import sys
import types
from typing import Any

_NAMES = ("matplotlib", "matplotlib.pyplot")


class _Deferred(types.ModuleType):
    """Stands in for a module until an attribute is read, then imports and delegates."""

    def __getattr__(self, attr: str) -> Any:
        name = self.__name__
        if sys.modules.get(name) is self:
            del sys.modules[name]
        return getattr(importlib.import_module(name), attr)


def import_toppra() -> types.ModuleType:
    """``toppra`` (imported once per process; matplotlib only if toppra plots)."""
    if "toppra" in sys.modules or any(n in sys.modules for n in _NAMES):
        return importlib.import_module("toppra")
    placeholders = {n: _Deferred(n) for n in _NAMES}
    placeholders["matplotlib"].pyplot = placeholders["matplotlib.pyplot"]  # type: ignore[attr-defined]  # read by ``import a.b as c``
    sys.modules.update(placeholders)
    try:
        return importlib.import_module("toppra")
    finally:
        for n, mod in placeholders.items():
            if sys.modules.get(n) is mod:
                del sys.modules[n]
