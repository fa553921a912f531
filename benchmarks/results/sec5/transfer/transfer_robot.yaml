# Transfer robot of the seed's Sec. 5: hands a member over to the assembly robot.
#
#   grab - rot180(twist) - rot180(pitch) - link - rot360(pitch, knee j3) - link - rot180(pitch) - rot180(twist) - grab
#
# The default biped's cells and dimensions (models/cellular_biped.yaml: 0.72 m links, reach
# below 1.68 m) with the two twist cells as 180 deg cells, so that the knee j3 is its one
# 360 deg cell: the seed's "motion1" (STEP(0, 0, 3, -90 deg)) turns it, swinging the open
# gripper B away from the member it has just handed over. Twist cells [-90, 90] deg suffice
# for a grasp (a member is symmetric under a half turn of the gripper about its approach).
# Speed 45 deg/s (the STEP law's peak for 90 deg in 3 s; the seed's 30 deg/s is the mean),
# acceleration 60 deg/s^2. Grippers close on balls and member tubes up to 45 mm radius and
# hold members up to 1.2 m long (the paper truss's members are 0.705 to 0.995 m).
# Regenerate the URDF: python -c "from trussmp.robot.urdf import regenerate_urdf; regenerate_urdf('models/transfer_robot.yaml')"
format: trussmp.robot/1
name: transfer_robot
units: m
notes: >-
  Sec. 5 transfer robot: the default biped's cells with rot180 twists, so that its only 360 deg
  cell is the knee j3 ("motion1", which turns the gripper away from the member after the
  handover). Dock to first pitch axis 0.31 m, pitch axis to knee 0.84 m on both sides; reach
  below 1.68 m. Joints: rot180 +-90 deg, knee +-180 deg, 45 deg/s, 60 deg/s^2.
modules:
  - {type: grab,   name: grip_a, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045, max_member_length: 1.2}
  - {type: rot180, name: j1, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot180, name: j2, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l1, length: 0.72, radius: 0.04, mass: 1.5}
  - {type: rot360, name: j3, axis: pitch, length: 0.14, radius: 0.05, mass: 1.2, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: link,   name: l2, length: 0.72, radius: 0.04, mass: 1.5}
  - {type: rot180, name: j4, axis: pitch, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: rot180, name: j5, axis: twist, length: 0.10, radius: 0.05, mass: 1.0, max_speed_deg_s: 45, max_accel_deg_s2: 60, max_torque_nm: 50}
  - {type: grab,   name: grip_b, length: 0.16, radius: 0.045, mass: 1.2, max_ball_radius: 0.045, max_member_length: 1.2}
