"""Progress bars on a terminal: tqdm on stderr, only when stderr is a TTY and not disabled."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterable
from typing import Any, TypeVar

T = TypeVar("T")

#: set this environment variable (to anything non-empty) to turn every progress bar off
DISABLE_ENV = "TRUSSMP_NO_PROGRESS"


def progress_enabled(enabled: bool | None = None) -> bool:
    """``enabled`` if given, else True when stderr is a terminal and ``TRUSSMP_NO_PROGRESS`` is unset."""
    if enabled is not None:
        return bool(enabled)
    if os.environ.get(DISABLE_ENV):
        return False
    isatty = getattr(sys.stderr, "isatty", None)
    try:
        return bool(isatty and isatty())
    except (ValueError, OSError):  # closed stream
        return False


def progress(iterable: Iterable[T] | None = None, total: int | None = None, desc: str | None = None,
             enabled: bool | None = None, **kwargs: Any) -> Any:
    """Wrap ``iterable`` in a tqdm bar on stderr (a transparent pass-through when disabled).

    ``enabled=None`` decides by :func:`progress_enabled`; pass ``False`` for machine output
    (e.g. ``--json``). With ``iterable=None`` and ``total`` the result is a manual bar:
    call ``.update(n)`` and ``.close()`` (or use it as a context manager).
    """
    from tqdm import tqdm

    return tqdm(iterable, total=total, desc=desc, disable=not progress_enabled(enabled), file=sys.stderr,
                leave=False, dynamic_ncols=True, **kwargs)
