# Default robot: a symmetric 5-DOF cellular biped (Climbot-like truss climber).
#
#   grab - rot360(twist) - rot180(pitch) - link - rot360(pitch, knee) - link - rot180(pitch) - rot360(twist) - grab
#
# Frames: q = (j1, j2, j3, j4, j5) from gripper A to gripper B; q = 0 is the straight chain.
# Each joint turns at the centre of its cell. Dock-to-dock length of the straight chain: 2.30 m.
#   dock -> first/last pitch axis (j2, j4):   0.16 + 0.10 + 0.05 = 0.31 m
#   pitch axis j2 -> knee axis j3:            0.05 + 0.72 + 0.07 = 0.84 m (same from j3 to j4)
# Reach (upright grips, both approaches +z, ball centres at the same height): the pitch axes
# j2 and j4 are then as far apart as the two ball centres, so any distance below 1.68 m is
# kinematically reachable (knee up; j2 = j4 = asin(d / 1.68), j3 = 180 deg - 2 j2) - this
# covers every step of the shipped truss: 0.705, 0.991, 0.995, 1.2166 and 1.405 m. The
# knee must fold to 130 deg for the 0.705 m step; it is a 360 deg cell for that reason.
# Bodies (exactly what the URDF, the planner, the verifier and the viewer use): each link
# is a capsule of radius 0.04 m and overall length 0.72 m (0.64 m segment), grippers capsules
# of radius 0.045 m from 0.045 m to 0.16 m above the ball centre, twist cells and the j2/j4
# hinges spheres of radius 0.05 m, the knee j3 a hinge barrel of radius 0.07 m, 0.10 m wide.
# Neighbouring bodies touch at one point and never overlap: each sits on the axis of the
# joint between them or is round about it. The link ends sit 0.07 m from the knee axis, so
# their end-sphere centres are 0.11 m from it and the links meet when the knee folds to
# 2 asin(0.04 / 0.11) short of straight, i.e. at |j3| = 137.3 deg (4.2 mm apart at 135 deg).
# The 0.705 m steps need 126-130.4 deg, so the knee keeps its full cell range and bodies two
# or more cells apart (l1 and l2 here) are checked against each other in planning and in
# verification: with the planner's 5 mm clearance per body, plans stay below 131.7 deg.
# Tilted grips: j1 and j5 only spin the grippers about their approach axes, so a grip is
# reachable only if both ball centres and both approach axes lie in one plane. With both
# approaches tilted by t in the step's vertical plane (+ = towards the other node), every
# truss step docks kinematically for t in [0, +30] deg (but on the 0.705 m steps t = 15 deg
# already needs |j3| = 138-142 deg, where the links meet, so only near-upright grips pass the
# self-collision check there); the rot180 limits of j2/j4 (+-90 deg) cut off
# t = -15 deg on the 1.2166 m step, t <= -30 deg on most steps and t = +45 deg on the
# 0.705 m slanted steps.
# Joint limits: rot180 cells +-90 deg, rot360 cells +-180 deg. Speed 30 deg/s (seed paper,
# Sec. 5); acceleration 60 deg/s^2 (full speed after 0.5 s). Torque limit 50 N m.
# The grippers close on ball heads up to 45 mm radius (truss: 40 mm balls, 15 mm struts);
# a gripper's collision body starts at that radius from its docking point (the ball centre).
# Regenerate the URDF with: python -c "from trussmp.robot.urdf import regenerate_urdf; regenerate_urdf()"
format: trussmp.robot/1
name: cellular_biped
units: m
notes: >-
  Symmetric 5-DOF biped: grab, rot360 twist, rot180 pitch, 0.72 m link, rot360 pitch knee,
  0.72 m link, rot180 pitch, rot360 twist, grab. Dock to first pitch axis 0.31 m, pitch axis
  to knee axis 0.84 m on both sides; straight chain 2.30 m dock to dock. With upright grips
  on balls at the same height it reaches any distance below 1.68 m, covering the truss steps
  0.705 to 1.405 m. Joints: rot180 +-90 deg, rot360 +-180 deg, 30 deg/s, 60 deg/s^2, 50 N m. Bodies:
  capsules (links r 0.04 m, grippers r 0.045 m), spheres (twist cells, j2/j4 hinges, r 0.05 m),
  knee barrel r 0.07 m; the knee's links (ends 0.07 m from its axis) meet at |j3| = 137.3 deg.
  Grippers close on ball heads up to 0.045 m radius (truss balls 0.04 m, struts 0.015 m).
modules:
  - {type: grab,   name: grip_a, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
  - {type: rot360, name: j1, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot180, name: j2, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l1, length: 0.72, radius: 0.04, mass: 1.5}
  - {type: rot360, name: j3, axis: pitch, length: 0.14, radius: 0.05, mass: 1.2, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l2, length: 0.72, radius: 0.04, mass: 1.5}
  - {type: rot180, name: j4, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j5, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: grab,   name: grip_b, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
