# A 7-DOF cellular climber for trusses whose nodes need approaches out of one plane
# (cubic and octet lattices, masts, ring segments): the default biped's cells plus a twist
# cell on each side of the knee.
#
#   grab - rot360(twist) - rot180(pitch) - link - rot360(twist) - rot360(pitch, knee) - rot360(twist) - link - rot180(pitch) - rot360(twist) - grab
#
# Frames: q = (j1, ..., j7) from gripper A to gripper B; q = 0 is the straight chain.
# Dock-to-dock length of the straight chain: 2.30 m (0.16 + 0.10 + 0.10 + 0.62 + 0.10 + 0.14 + 0.10
# + 0.62 + 0.10 + 0.10 + 0.16).
#   dock -> first/last pitch axis (j2, j6):   0.16 + 0.10 + 0.05 = 0.31 m
#   pitch axis j2 -> knee axis j4:            0.05 + 0.62 + 0.10 + 0.07 = 0.84 m (same from j4 to j6)
# So its reach equals the biped's (pitch axes up to 1.68 m apart). The twists j3 and j5 turn
# the knee's axis out of the plane of j2 and j6: with gripper A holding, j7 only spins the
# free gripper and j1..j6 place it, one joint more than the 5 grip constraints (position and
# approach axis), so the two approaches need not share a plane with the step. Joint limits: rot180 +-90 deg, rot360 +-180 deg; 30 deg/s (seed Sec. 5),
# 60 deg/s^2, 50 N m, as the biped's cells.
# Regenerate the URDF with:
#   python -c "from trussmp.robot.urdf import regenerate_urdf; regenerate_urdf('models/cellular_7dof.yaml')"
format: trussmp.robot/1
name: cellular_7dof
units: m
notes: >-
  7-DOF climber: grab, rot360 twist, rot180 pitch, 0.62 m link, rot360 twist, rot360 pitch knee,
  rot360 twist, 0.62 m link, rot180 pitch, rot360 twist, grab. Dock to first pitch axis 0.31 m,
  pitch axis to knee axis 0.84 m on both sides; straight chain 2.30 m dock to dock (the biped's
  reach). The twists beside the knee free the approaches from the plane of the step.
  Joints: rot180 +-90 deg, rot360 +-180 deg, 30 deg/s, 60 deg/s^2, 50 N m.
modules:
  - {type: grab,   name: grip_a, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
  - {type: rot360, name: j1, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot180, name: j2, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l1, length: 0.62, radius: 0.04, mass: 1.3}
  - {type: rot360, name: j3, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j4, axis: pitch, length: 0.14, radius: 0.05, mass: 1.2, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j5, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l2, length: 0.62, radius: 0.04, mass: 1.3}
  - {type: rot180, name: j6, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j7, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: grab,   name: grip_b, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
