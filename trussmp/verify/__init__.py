"""An independent second check of trajectories: Pinocchio kinematics and coal geometry.

Nothing here comes from :mod:`trussmp.collision` or the robot's module file: the robot's
kinematics and shapes are read from its URDF (``pin.buildModelsFromUrdf``), every
``<collision>`` element as written (a capsule is a cylinder plus two end spheres there),
placed by Pinocchio's forward kinematics; the truss, obstacles and allowed-contact rule
are rebuilt with coal. The rule is the one the FCL scene documents, implemented another
way: every strut is cut at its end zones into up to three coal cylinders (zone of the
first node, middle, zone of the second node), and per stance the pieces and balls a
gripper may touch are left out of that gripper's static set.

Which links are grippers, and which links are neighbours, comes from the URDF's tree:
gripper ``A``/``B`` is the link with collision geometry nearest to the docking frame
``dock_a``/``dock_b``; links joined by one joint are neighbours and never checked
against each other (self pairs are links two or more joints apart). The strut end zone
is ``node_radius`` plus the gripper body's length along its docking axis.

Margin: every robot element grows by ``margin`` (spheres and cylinders in radius, boxes
by ``2 * margin`` per side, a cylinder also ``2 * margin`` in length unless both its ends
carry a sphere of its radius, which makes the union exactly the inflated capsule).

Broad phase, so that the cost follows the robot's neighbourhood and not the truss: per
stance only the static shapes within reach of the holding gripper's docking point are
kept (the reach is a bound from the URDF's joint offsets), and they go into coal
``DynamicAABBTreeCollisionManager`` trees (one for the body, one per gripper without what
that gripper may touch), collided against the robot's own trees.

Stances are duck-typed: anything with ``gripper`` ("A"/"B"), ``node``, ``base_pose`` (4x4)
and optionally ``allowed`` (gripper -> node ids), such as ``trussmp.collision.Stance``.
:func:`check_files` checks a written plan from its files alone.

Parts: :mod:`.urdf_robot` (the robot read from its URDF), :mod:`.statics` (truss and
obstacles as coal shapes), :mod:`.verifier` (the two per stance), :mod:`.files` (checks of
configurations, segments and written plans).
"""

from __future__ import annotations

from .files import Failure, FileStance, check_files, file_stances, verify_configurations
from .urdf_robot import GROUPS, UrdfRobot
from .verifier import Verifier

__all__ = ["GROUPS", "Failure", "FileStance", "UrdfRobot", "Verifier", "check_files", "file_stances",
           "verify_configurations"]
