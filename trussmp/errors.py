"""One exception hierarchy for misuse: bad files, unknown nodes, bad options.

An unsolvable query is never an exception: planners return a status.
"""

from __future__ import annotations


class TrussmpError(ValueError):
    """Base class of every error trussmp raises for bad input."""


class TrussFileError(TrussmpError):
    """A truss file (or truss data) is malformed; the message names file and field."""


class QueryError(TrussmpError):
    """A planning query is ill-posed: unknown, blocked or equal start/goal, bad reach."""


class OptionError(TrussmpError):
    """A planner option is out of range; the message names the option."""


class RobotFileError(TrussmpError):
    """A robot module file is malformed; the message names file and field."""


class TrajectoryFileError(TrussmpError):
    """A trajectory file is malformed or names a missing file."""


class OutputError(TrussmpError):
    """An output file cannot be written; the message names the path."""


class MissingExtraError(TrussmpError, ImportError):
    """An optional dependency is missing; the message names the pip extra."""
