"""The contract between the robot model and the collision scene.

Conventions (shared by robot/, collision.py, motion/):

* Joint vector ``q`` is always in the order of the robot's ``joint_names`` from
  gripper A to gripper B, whichever gripper holds.
* ``stance`` is ``"A"`` (gripper A holds a ball head, B is free) or ``"B"``.
* A grip on a node with approach direction ``a`` (unit vector from the ball
  centre out to the robot) puts the gripper's *docking frame* at the ball centre
  with its z axis along ``a``. The holding gripper's docking frame in the world
  is the stance's ``base_pose`` (4x4); the free gripper is docked when its
  docking frame equals the target grip pose (origin at the target ball centre,
  z along the target approach).
* Every collision shape is expressed in the frame of the link that carries it
  (``LinkShape.offset``); the robot reports world placements of those link
  frames for a given ``q``, stance and base pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class LinkShape:
    """One collision primitive carried by a robot link.

    kind: ``"capsule"`` (dims = (radius, length)), ``"cylinder"`` (radius, length),
    ``"sphere"`` (radius,) or ``"box"`` (x, y, z side lengths). Capsules and
    cylinders run along the local z axis of ``offset`` and are centred at its origin.
    ``gripper``: ``"A"``/``"B"`` for shapes of a grabbing cell, else ``None``.
    ``index``: position of the carrying link along the chain (0 = gripper A's link),
    used to skip self-collision between neighbouring links.
    """

    name: str
    link: str
    kind: str
    dims: tuple[float, ...]
    offset: np.ndarray = field(default_factory=lambda: np.eye(4))
    gripper: str | None = None
    index: int = 0
