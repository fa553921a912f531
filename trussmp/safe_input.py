"""Bounded, safe reading of input files: JSON and YAML text, values for messages, numbers.

Every input file goes through :func:`read_text` (a size cap, strict UTF-8) and then
:func:`parse_json` or :func:`parse_yaml`. Both refuse structures nested deeper than
:data:`MAX_DEPTH` without recursing into them, and YAML is read with PyYAML's safe
loader extended to refuse aliases (so an alias bomb costs nothing) and to cap the
number of nodes. Any failure becomes the caller's :class:`~trussmp.errors.TrussmpError`
subclass with a one-line message naming the file.

:func:`short` formats a value for a message, cut to a few dozen characters whatever
its size or depth; :func:`real` accepts only finite real numbers of sane magnitude.
"""

from __future__ import annotations

import json
import os
import re
import reprlib
from typing import Any

from .errors import TrussmpError

#: default cap on an input file's size (bytes)
MAX_BYTES = 256 * 1024 * 1024  # a 10^6-node lattice as save_truss writes it is 160 MB
#: deepest nesting of lists/objects accepted in an input file
MAX_DEPTH = 64
#: most YAML nodes (scalars, lists, mappings) accepted in one file
MAX_YAML_NODES = 200_000
#: bytes read at a time
_CHUNK = 1 << 20
#: longest text :func:`short` returns
SHORT = 40
#: largest magnitude :func:`real` accepts by default
MAX_ABS = 1e15
#: longest integer literal Python converts (``sys.get_int_max_str_digits``)
_MAX_INT_DIGITS = 4300

_repr = reprlib.Repr()
_repr.maxlevel = 2
_repr.maxstring = SHORT
_repr.maxother = SHORT
_repr.maxlong = SHORT
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 4


def short(value: Any, limit: int = SHORT) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, safe for huge or deep values."""
    if isinstance(value, int) and not isinstance(value, bool) and value.bit_length() > 100:
        return f"<integer of {len(str(abs(value))) if value.bit_length() < 14000 else 'over 4000'} digits>"
    try:
        text = _repr.repr(value)
    except (ValueError, RecursionError, OverflowError):  # e.g. an int too long for str()
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def short_path(path: str | os.PathLike, limit: int = 120) -> str:
    """A file path for a message: whole up to ``limit`` characters, else its tail."""
    text = os.fspath(path) if not isinstance(path, str) else path
    text = str(text)
    return text if len(text) <= limit else "..." + text[-(limit - 3):]


def real(value: Any, where: str, error: type[TrussmpError], max_abs: float = MAX_ABS) -> float:
    """``value`` as a float if it is a finite int or float with ``|value| <= max_abs``.

    Booleans, strings, huge integers, inf and NaN raise ``error`` naming ``where``.
    """
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise error(f"{where}: expected a number, got {short(value)}")
    if isinstance(value, float) and value != value:
        raise error(f"{where}: expected a finite number, got nan")
    if not -max_abs <= value <= max_abs:  # exact for ints of any size
        raise error(f"{where}: expected a finite number of magnitude at most {max_abs:g}, got {short(value)}")
    return float(value)


def read_text(path: str | os.PathLike, error: type[TrussmpError], what: str, max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of a file of at most ``max_bytes`` bytes; every failure raises ``error``."""
    p = short_path(path)
    try:
        with open(path, "rb") as fh:
            chunks, size = [], 0
            while size <= max_bytes:  # chunks: no buffer of the cap's size up front
                chunk = fh.read(min(_CHUNK, max_bytes + 1 - size))
                if not chunk:
                    break
                chunks.append(chunk)
                size += len(chunk)
            data = b"".join(chunks)
    except FileNotFoundError:
        raise error(f"{p}: no such {what} file") from None
    except IsADirectoryError:
        raise error(f"{p}: is a folder, not a {what} file") from None
    except OSError as exc:
        raise error(f"{p}: cannot read: {exc.strerror or type(exc).__name__}") from None
    if len(data) > max_bytes:
        raise error(f"{p}: larger than {max_bytes} bytes; not read")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise error(f"{p}: not UTF-8 text (invalid byte at line {line}, byte offset {exc.start})") from None


def _line_col(text: str, pos: int) -> str:
    line = text.count("\n", 0, pos) + 1
    return f"line {line} column {pos - (text.rfind(chr(10), 0, pos) + 1) + 1}"


_BRACKETS = re.compile(r'"(?:[^"\\]|\\.)*"|[\[\]{}]')
_LONG_INT = re.compile(r"\d{" + str(_MAX_INT_DIGITS + 1) + ",}")


def _bracket_depth_bound(text: str) -> int:
    """An upper bound of the JSON nesting depth of ``text`` (brackets in strings count too).

    Vectorised over 1 MiB blocks, so the extra memory stays a few MiB whatever the size.
    """
    import numpy as np

    data = text.encode("utf-8", "surrogatepass")
    step = np.zeros(256, dtype=np.int64)
    step[[ord("["), ord("{")]] = 1
    step[[ord("]"), ord("}")]] = -1
    depth = best = 0
    for lo in range(0, len(data), _CHUNK):
        block = np.frombuffer(data, dtype=np.uint8, count=min(_CHUNK, len(data) - lo), offset=lo)
        run = np.cumsum(step[block]) + depth
        best = max(best, int(run.max()))
        depth = int(run[-1])
    return best


def _json_too_deep(text: str, max_depth: int) -> int | None:
    """Offset of the first bracket opening level ``max_depth + 1``, skipping strings; None if none."""
    depth = 0
    for m in _BRACKETS.finditer(text):
        c = m.group()
        if c in "[{":
            depth += 1
            if depth > max_depth:
                return m.start()
        elif c in "]}":
            depth -= 1
    return None


_SURROGATE_ESCAPE = re.compile(r"\\(?:u|U0000)[dD][89a-fA-F][0-9a-fA-F]{2}")


def _no_lone_surrogates(value: Any, text: str, where: str, error: type[TrussmpError]) -> Any:
    """``value`` unless one of its strings holds a lone surrogate (only an escape can make one)."""
    if not _SURROGATE_ESCAPE.search(text):
        return value
    stack = [value]
    while stack:
        v = stack.pop()
        if isinstance(v, dict):
            stack.extend(v.keys())
            stack.extend(v.values())
        elif isinstance(v, list):
            stack.extend(v)
        elif isinstance(v, str):
            try:
                v.encode("utf-8")
            except UnicodeEncodeError:
                raise error(f"{where}: a string holds an unpaired surrogate escape (\\uD800-\\uDFFF)") from None
    return value


def parse_json(text: str, where: str, error: type[TrussmpError], max_depth: int = MAX_DEPTH) -> Any:
    """Parse JSON text; malformed, too deep or unconvertible input raises ``error`` naming ``where``."""
    if _bracket_depth_bound(text) > max_depth:  # only then can it nest too deeply
        pos = _json_too_deep(text, max_depth)
        if pos is not None:
            raise error(f"{where}: JSON nested deeper than {max_depth} levels at {_line_col(text, pos)}")
    try:
        value = json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{where}: malformed JSON at line {exc.lineno} column {exc.colno}: {exc.msg}") from None
    except RecursionError:
        raise error(f"{where}: JSON nested too deeply") from None
    except ValueError:  # an integer literal beyond Python's digit limit
        m = _LONG_INT.search(text)
        at = f" at {_line_col(text, m.start())}" if m else ""
        raise error(f"{where}: a number{at} has more than {_MAX_INT_DIGITS} digits") from None
    return _no_lone_surrogates(value, text, where, error)


def _yaml_loader() -> type:
    import yaml
    from yaml.composer import ComposerError

    class BoundedSafeLoader(yaml.SafeLoader):
        """PyYAML's safe loader, refusing aliases and capping nesting depth and node count."""

        def __init__(self, stream: str) -> None:
            super().__init__(stream)
            self._depth = 0
            self._nodes = 0

        def compose_node(self, parent, index):
            if self.check_event(yaml.AliasEvent):
                mark = self.peek_event().start_mark
                raise ComposerError(None, None, "aliases (*name) are not allowed", mark)
            self._nodes += 1
            if self._nodes > MAX_YAML_NODES:
                raise ComposerError(None, None, f"more than {MAX_YAML_NODES} values", self.peek_event().start_mark)
            if self._depth >= MAX_DEPTH:
                raise ComposerError(None, None, f"nested deeper than {MAX_DEPTH} levels",
                                    self.peek_event().start_mark)
            self._depth += 1
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1

    return BoundedSafeLoader


_LOADER: type | None = None


def parse_yaml(text: str, where: str, error: type[TrussmpError]) -> Any:
    """Parse YAML text with the safe, bounded loader; any failure raises ``error`` naming ``where``.

    Tags that construct Python objects (``!!python/object``...) fail as in ``yaml.safe_load``.
    """
    global _LOADER
    import yaml

    if _LOADER is None:
        _LOADER = _yaml_loader()
    loader = None
    try:
        loader = _LOADER(text)  # the reader refuses non-printable characters here
        value = loader.get_single_data()
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" at line {mark.line + 1} column {mark.column + 1}" if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
        raise error(f"{where}: malformed YAML{at}: {_cut(problem)}") from None
    except RecursionError:
        raise error(f"{where}: YAML nested too deeply") from None
    except (ValueError, OverflowError) as exc:  # e.g. an int beyond the digit limit, an impossible date
        raise error(f"{where}: malformed YAML: {_cut(str(exc).splitlines()[0] if str(exc) else type(exc).__name__)}"
                    ) from None
    finally:
        if loader is not None:
            loader.dispose()
    return _no_lone_surrogates(value, text, where, error)


def _cut(text: str, limit: int = 80) -> str:
    return text if len(text) <= limit else text[: limit - 3] + "..."


def load_json_file(path: str | os.PathLike, error: type[TrussmpError], what: str,
                   max_bytes: int | None = None) -> Any:
    """Read and parse a JSON file with every bound of this module (size: ``MAX_BYTES`` unless given)."""
    return parse_json(read_text(path, error, what, MAX_BYTES if max_bytes is None else max_bytes), short_path(path),
                      error)
