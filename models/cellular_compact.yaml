# A compact 5-DOF cellular biped for dense lattices (cubic lattices of 1 m cells): the default
# biped's cells with links of 0.48 m instead of 0.72 m.
#
#   grab - rot360(twist) - rot180(pitch) - link - rot360(pitch, knee) - link - rot180(pitch) - rot360(twist) - grab
#
# Frames: q = (j1, ..., j5) from gripper A to gripper B; q = 0 is the straight chain.
# Dock-to-dock length of the straight chain: 1.82 m (0.16 + 0.10 + 0.10 + 0.48 + 0.14 + 0.48 + 0.10
# + 0.10 + 0.16).
#   dock -> first/last pitch axis (j2, j4):   0.16 + 0.10 + 0.05 = 0.31 m (as the default biped)
#   pitch axis j2 -> knee axis j3:            0.05 + 0.48 + 0.07 = 0.60 m (0.84 m on the default biped)
# Reach (upright grips, both approaches +z, ball centres at the same height): pitch axes up to
# 1.20 m apart, so every 1 m edge of a cubic lattice docks with upright or tilted grips, and the
# 1.414 m face diagonals are out of reach (the step graph at the robot's own reach holds the edges
# only). Why shorter links: docked on a 1 m edge the default biped's knee stands 0.31 + 0.68 = 0.98 m
# off the edge, so it fills a lattice cell's diagonal plane and every swing inside the lattice
# sweeps across struts; this chain's knee stands 0.31 + 0.33 = 0.64 m off the edge, inside one cell.
# Bodies as the default biped's: links capsules of radius 0.04 m (0.40 m segments), grippers capsules
# of radius 0.045 m, twist cells and the j2/j4 hinges spheres of radius 0.05 m, the knee barrel
# radius 0.07 m; the links meet when the knee folds to |j3| = 137.3 deg (1 m steps need about 67 deg).
# Joint limits: rot180 +-90 deg, rot360 +-180 deg; 30 deg/s (seed Sec. 5), 60 deg/s^2, 50 N m.
# Regenerate the URDF with:
#   python -c "from trussmp.robot.urdf import regenerate_urdf; regenerate_urdf('models/cellular_compact.yaml')"
format: trussmp.robot/1
name: cellular_compact
units: m
notes: >-
  Compact 5-DOF biped for dense lattices: grab, rot360 twist, rot180 pitch, 0.48 m link, rot360 pitch
  knee, 0.48 m link, rot180 pitch, rot360 twist, grab. Dock to first pitch axis 0.31 m, pitch axis to
  knee axis 0.60 m on both sides; straight chain 1.82 m dock to dock; with upright grips it reaches
  distances below 1.20 m (the 1 m edges of a cubic lattice, not its 1.414 m face diagonals). Docked on
  a 1 m edge its knee stands 0.64 m off the edge (the default biped's 0.98 m), inside one lattice cell.
  Joints: rot180 +-90 deg, rot360 +-180 deg, 30 deg/s, 60 deg/s^2, 50 N m.
modules:
  - {type: grab,   name: grip_a, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
  - {type: rot360, name: j1, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot180, name: j2, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l1, length: 0.48, radius: 0.04, mass: 1.0}
  - {type: rot360, name: j3, axis: pitch, length: 0.14, radius: 0.05, mass: 1.2, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l2, length: 0.48, radius: 0.04, mass: 1.0}
  - {type: rot180, name: j4, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j5, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: grab,   name: grip_b, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
