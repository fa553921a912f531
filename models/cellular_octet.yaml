# A short 7-DOF cellular climber sized to an octet lattice of 1 m cubes (struts 0.707 m between
# nearest face-centred-cubic neighbours): the 7-DOF chain's cells with 0.20 m links instead of
# 0.62 m, and the two pitch cells next to the grippers as rot360 cells.
#
#   grab - rot360(twist) - rot360(pitch) - link - rot360(twist) - rot360(pitch, knee) - rot360(twist) - link - rot360(pitch) - rot360(twist) - grab
#
# Frames: q = (j1, ..., j7) from gripper A to gripper B; q = 0 is the straight chain.
# Dock-to-dock length of the straight chain: 1.46 m (0.16 + 0.10 + 0.10 + 0.20 + 0.10 + 0.14 + 0.10
# + 0.20 + 0.10 + 0.10 + 0.16).
#   dock -> first/last pitch axis (j2, j6):   0.16 + 0.10 + 0.05 = 0.31 m (as every shipped climber)
#   pitch axis j2 -> knee axis j4:            0.05 + 0.20 + 0.10 + 0.07 = 0.42 m (0.84 m on cellular_7dof)
# Reach (trussmp robot info): 0.759 m, above the lattice's 0.707 m step and below its 1 m axis
# distance, so the step graph at the robot's own reach holds exactly the nearest-neighbour steps.
# Why this size: at an interior node the free approaches point into the node's six octahedra (axis
# directions, 45 deg from the nearest struts) and eight tetrahedra (body diagonals, 35 deg); an
# octahedron's insphere has radius 0.289 m, its triangular windows an inscribed circle of 0.204 m
# (0.189 m clear of the 15 mm struts). Every body here has radius <= 0.07 m (links 0.04 m, grippers
# 0.045 m, cells 0.05 m, knee barrel 0.07 m), so it passes a window with room; the 0.42 m pitch-to-knee
# arm keeps the knee of a docked 0.707 m step within about 0.4 m of the step, inside the voids next to
# the strut instead of 0.7-1.0 m away across several of them (cellular_7dof). rot360 pitch cells let a
# gripper fold back past 90 deg, which docking between 12 struts needs.
# Joint limits: rot360 +-180 deg; 30 deg/s (seed Sec. 5), 60 deg/s^2, 50 N m.
# Regenerate the URDF with:
#   python -c "from trussmp.robot.urdf import regenerate_urdf; regenerate_urdf('models/cellular_octet.yaml')"
format: trussmp.robot/1
name: cellular_octet
units: m
notes: >-
  Short 7-DOF climber for octet lattices of 1 m cubes: grab, rot360 twist, rot360 pitch, 0.20 m link,
  rot360 twist, rot360 pitch knee, rot360 twist, 0.20 m link, rot360 pitch, rot360 twist, grab. Dock to
  first pitch axis 0.31 m, pitch axis to knee axis 0.42 m on both sides; straight chain 1.46 m dock to
  dock; reach 0.759 m (the 0.707 m nearest-neighbour steps, not the 1 m axis steps).
  Joints: rot360 +-180 deg, 30 deg/s, 60 deg/s^2, 50 N m.
modules:
  - {type: grab,   name: grip_a, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
  - {type: rot360, name: j1, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j2, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l1, length: 0.20, radius: 0.04, mass: 0.5}
  - {type: rot360, name: j3, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j4, axis: pitch, length: 0.14, radius: 0.05, mass: 1.2, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j5, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l2, length: 0.20, radius: 0.04, mass: 0.5}
  - {type: rot360, name: j6, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot360, name: j7, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 30, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: grab,   name: grip_b, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045}
