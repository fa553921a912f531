# Assembly robot of the seed's Sec. 5: holds the truss with gripper A, carries a member in gripper B.
#
#   grab - rot180(pitch, j1) - link l1 - rot360(yaw, j2) - link l2 - grab
#
# q = (j1, j2). j1 is the 180 deg cell ("motion3": swings the arm over, installing the member),
# j2 the second rotating cell, a 360 deg yaw cell ("motion2": turns the member about the axis
# normal to the arm). With j1 = +90 deg the arm lies along the base frame's x and j2's axis is
# the base frame's -z (the approach at the held node), so motion2 turns the member about that
# axis; motion3 turns everything past j1 by -180 deg about j1's axis (the base frame's y).
# Lengths are derived from the paper truss so that the Sec. 5 drives seat the member
# in strut position 17-16 from node 9 (docs/assembly.md):
#   dock_a -> j1 axis: 0.16 + 0.05 = 0.21 m
#   j1 axis -> j2 axis: 0.05 + 0.39572 + 0.05 = 0.49572 m = half the lateral bay 991.44 mm
#   j2 axis -> dock_b: 0.05 + 0.46301 + 0.16 = 0.67301 m, so that 0.67301^2 + 0.21^2 = 0.70513^2,
#   the squared distance of node 9 from the line through nodes 16 and 17 (the web diagonal 705.13 mm).
# Limits: j1 [-90, 90] deg (the full 180 deg cell: motion3 runs from +90 to -90), j2 [-180, 180] deg.
# Speed 45 deg/s: the STEP law's peak is 1.5 x the mean speed, 1.5 x 90 deg / 3 s = 45 deg/s, so the
# seed's 30 deg/s (its mean speed) cannot hold as a limit; acceleration 60 deg/s^2 (the STEP peak
# 6 x 90 deg / 3^2 s^2 = 60 deg/s^2 for motion2 and 6 x 180 / 6^2 = 30 deg/s^2 for motion3).
# Grippers as the default robot's (balls and member tubes up to 45 mm radius; members up to 1.2 m).
# Regenerate the URDF: python -c "from trussmp.robot.urdf import regenerate_urdf; regenerate_urdf('models/assembly_robot.yaml')"
format: trussmp.robot/1
name: assembly_robot
units: m
notes: >-
  Sec. 5 assembly robot: grab, rot180 pitch j1 (motion3), 0.39572 m link, rot360 yaw j2
  (motion2), 0.46301 m link, grab. Dock to j1 axis 0.21 m, j1 to j2 axis 0.49572 m, j2 axis to
  dock 0.67301 m (derived from the paper truss, see docs/assembly.md). j1 [-90, 90] deg, j2
  [-180, 180] deg, 45 deg/s (the STEP law's peak for 90 deg in 3 s), 60 deg/s^2.
modules:
  - {type: grab,   name: grip_a, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045, max_member_length: 1.2}
  - {type: rot180, name: j1, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l1, length: 0.39572, radius: 0.04, mass: 0.9}
  - {type: rot360, name: j2, axis: yaw, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l2, length: 0.46301, radius: 0.04, mass: 1.0}
  - {type: grab,   name: grip_b, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045, max_member_length: 1.2}
