# Two robots that must cross on the paper truss: one goes 9 -> 21, the other 21 -> 9.
# trussmp mission models/mission_paper_cross.yaml --out cross/
format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: r1, robot: default, start: 9, holding: A, goal: 21}
  - {name: r2, robot: default, start: 21, holding: A, goal: 9}
obstacles: []
