# Two robots that swap ends on the paper truss: one goes 9 -> 21, the other 21 -> 9.
# Their own fastest routes (as the planner refines them) do not meet; tests/test_mission.py adds a
# third robot (7 -> 18) in the way to force conflicts that CCBS must resolve.
# trussmp mission models/mission_paper_cross.yaml --out cross/
format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: r1, robot: default, start: 9, holding: A, goal: 21}
  - {name: r2, robot: default, start: 21, holding: A, goal: 9}
obstacles: []
