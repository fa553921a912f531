"""Argument types and flags shared by the subcommands of ``trussmp`` (core and viz)."""

from __future__ import annotations

import argparse


def seed_type(text: str) -> int:
    """argparse type of --seed: a non-negative integer."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}") from None
    if value < 0:
        raise argparse.ArgumentTypeError(f"expected a non-negative integer, got {text!r}")
    return value


def add_reach(p: argparse.ArgumentParser, from_robot: bool = True) -> None:
    """--reach-min/--reach-max; with ``from_robot`` the default longest step is the robot's reach."""
    from .steps import DEFAULT_REACH

    p.add_argument("--reach-min", type=float, default=0.0, help="shortest step in metres (default 0)")
    if from_robot:
        p.add_argument("--reach-max", type=float, default=None,
                       help="longest step in metres (default: the robot's reach, see 'trussmp robot info')")
    else:
        p.add_argument("--reach-max", type=float, default=DEFAULT_REACH[1],
                       help=f"longest step in metres (default {DEFAULT_REACH[1]:g})")


__all__ = ["add_reach", "seed_type"]
