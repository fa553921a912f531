# One robot and a box that sweeps along the top chord x = 0.99 m, across node 18, between t = 5 s and 15 s.
# trussmp mission models/mission_moving_box.yaml --out box/
format: trussmp.mission/1
truss: paper
seed: 1
robots:
  - {name: r1, robot: default, start: 16, holding: A, goal: 19}
obstacles:
  - name: sweeper
    type: box
    size: [0.3, 0.3, 0.3]
    keyframes:
      - {t: 5.0, center: [0.99, -0.5, 0.5]}
      - {t: 15.0, center: [0.99, 4.5, 0.5]}
