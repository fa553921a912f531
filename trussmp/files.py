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


def atomic_write(path: str | os.PathLike, write: Callable[[IO[bytes]], object]) -> Path:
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


# ---- whole folders ------------------------------------------------------------------------
#: temporary siblings of a folder being written: ``.NAME.tmp-PID-RANDOM`` (staging) and
#: ``.NAME.old-PID-RANDOM`` (the previous folder on its way out)
_STAGING_TAGS = ("tmp", "old")


def _staging_prefix(target: Path, tag: str) -> str:
    return f".{target.name}.{tag}-"


def _staging_pid(entry: str, target: Path) -> int | None:
    """The writer's pid if ``entry`` names a staging sibling of ``target``, else ``None``."""
    for tag in _STAGING_TAGS:
        prefix = _staging_prefix(target, tag)
        if entry.startswith(prefix):
            pid, _, rest = entry[len(prefix):].partition("-")
            if pid.isdigit() and rest:
                return int(pid)
    return None


def _pid_alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # exists, another user's
        return True
    return True


def staging_leftovers(target: str | os.PathLike) -> list[Path]:
    """Staging siblings of ``target`` whose writer is no longer running (left by a kill)."""
    target = Path(target)
    parent = target.parent
    try:
        names = os.listdir(parent)
    except OSError:
        return []
    out = []
    for name in names:
        pid = _staging_pid(name, target)
        if pid is not None and not _pid_alive(pid):
            out.append(parent / name)
    return sorted(out)


def _remove_tree(path: Path) -> None:
    import shutil

    shutil.rmtree(path, ignore_errors=True)


def _rename_exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2(RENAME_EXCHANGE)``); False if unsupported."""
    import ctypes
    import sys

    if not sys.platform.startswith("linux"):
        return False
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    at_fdcwd, rename_exchange = -100, 2
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    if fn(at_fdcwd, os.fsencode(a), at_fdcwd, os.fsencode(b), rename_exchange) == 0:
        return True
    err = ctypes.get_errno()
    if err in (22, 38, 95):  # EINVAL, ENOSYS, EOPNOTSUPP: file system or kernel cannot
        return False
    raise OSError(err, os.strerror(err), str(b))


class AtomicDirectory:
    """Write a folder's whole content, then put it in place in one step.

    ``with AtomicDirectory(target) as tmp:`` yields a fresh staging folder beside
    ``target`` (``.NAME.tmp-PID-RANDOM``); fill it. On a clean exit the staging folder
    becomes ``target``; on an exception it is removed and ``target`` is untouched.

    Guarantee, whatever moment the process is killed: ``target`` does not exist, or holds
    the previous complete content, or the new complete content. A previous ``target``
    (a folder) is replaced by swapping the two atomically where the system allows it
    (Linux ``renameat2``); elsewhere it is renamed aside to ``.NAME.old-PID-RANDOM``, the
    new folder renamed in, and the old one removed, so a kill between the two renames
    leaves no ``target`` but both sets intact. Staging siblings left by a killed writer
    are recognisable by name and removed by the next writer of the same target.
    """

    def __init__(self, target: str | os.PathLike) -> None:
        self.target = Path(target)
        self.path: Path | None = None

    def __enter__(self) -> Path:
        target = self.target
        if target.exists() and not target.is_dir():
            raise OutputError(f"{target}: exists and is not a folder")
        for stale in staging_leftovers(target):
            _remove_tree(stale)
        try:
            self.path = Path(tempfile.mkdtemp(prefix=_staging_prefix(target, "tmp") + f"{os.getpid()}-",
                                              dir=target.parent))
            umask = os.umask(0)
            os.umask(umask)
            os.chmod(self.path, 0o777 & ~umask)  # mkdtemp makes 0700 folders
        except OSError as exc:
            raise OutputError(f"{target}: cannot write: {exc.strerror or exc}") from None
        return self.path

    def __exit__(self, exc_type: object, exc: object, tb: object) -> None:
        assert self.path is not None
        if exc_type is not None:
            _remove_tree(self.path)
            return
        try:
            self.commit()
        except BaseException:
            _remove_tree(self.path)
            raise

    def commit(self) -> None:
        assert self.path is not None
        target, new = self.target, self.path
        try:
            if not os.path.lexists(target):
                os.rename(new, target)
                return
            if not target.is_dir() or target.is_symlink():
                raise OutputError(f"{target}: exists and is not a folder")
            if _rename_exchange(new, target):
                _remove_tree(new)  # now holds the previous content
                return
            old = Path(tempfile.mkdtemp(prefix=_staging_prefix(target, "old") + f"{os.getpid()}-",
                                        dir=target.parent))
            os.rename(target, old / "content")
            os.rename(new, target)
            _remove_tree(old)
        except OSError as exc:
            raise OutputError(f"{target}: cannot write: {exc.strerror or exc}") from None
