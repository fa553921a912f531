"""Reading and writing files: atomic writes and JSON reads with one-line errors.

Nothing written is left half-done: content goes to a temporary file in the target's
folder, which then replaces the target (``os.replace``). Failures become
:class:`~trussmp.errors.OutputError` naming the path.
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import IO, Any

from .errors import OutputError, TrussmpError


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], None]) -> Path:
    """Call ``write(fh)`` on a temporary binary file, then move it onto ``path``."""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600 files; give the usual permissions
        os.replace(tmp, path)
    except OSError as exc:
        _unlink(tmp)
        raise OutputError(f"{path}: cannot write: {exc.strerror or exc}") from None
    except BaseException:
        _unlink(tmp)
        raise
    return path


def _unlink(tmp: str) -> None:
    if os.path.exists(tmp):
        os.unlink(tmp)


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    """Write ``text`` (UTF-8, ``\\n`` line ends) to ``path`` atomically."""
    data = text.encode("utf-8")
    return atomic_write(path, lambda fh: fh.write(data))


def read_json(path: str | os.PathLike, error: type[TrussmpError], what: str) -> Any:
    """Parse a JSON file; missing, unreadable, oversized, non-UTF-8, too deep or malformed files
    raise ``error`` naming the path (see :mod:`trussmp.safe_input`)."""
    from .safe_input import load_json_file

    return load_json_file(path, error, what)


def dumps_strict(obj: Any, **kw: Any) -> str:
    """``json.dumps`` that always writes strict JSON: non-finite floats become ``null``.

    numpy scalars and arrays and paths are converted; other objects go through ``float``.
    """
    return json.dumps(_finite(obj), allow_nan=False, **kw)


def _finite(obj: Any) -> Any:
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: _finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_finite(v) for v in obj]
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    import numpy as np

    if isinstance(obj, np.ndarray):
        return _finite(obj.tolist())
    if isinstance(obj, np.generic):
        return _finite(obj.item())
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return _finite(float(obj))  # as json.dumps(default=float); raises TypeError if it is no number
