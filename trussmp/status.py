"""The outcome of a query, shared by route planning and motion refinement.

A route planner answers FOUND, NO_ROUTE or TIME_LIMIT; a motion plan may also answer
NO_MOTION (a route exists but no step sequence of it could be refined). An
unsolvable query is one of these statuses, never an exception.
"""

from __future__ import annotations

from enum import StrEnum


class Status(StrEnum):
    FOUND = "FOUND"
    NO_ROUTE = "NO_ROUTE"
    NO_MOTION = "NO_MOTION"
    TIME_LIMIT = "TIME_LIMIT"


__all__ = ["Status"]
