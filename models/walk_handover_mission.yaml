# Two robots, the lists an assembly plan exports: the transfer robot on node 4 takes a member from a
# rack at node 3, seats it in 3-7 and lets go, walks to node 8, takes a second member from a rack at
# node 4 and hands it over to the assembly robot (node 12), then walks away to node 7; the assembly
# robot seats the member in 20-13 once the transfer robot has gone (after) and lets go. The truss is
# the paper truss without both struts (walk_truss.json). docs/assembly.md, "Task lists executed".
#   trussmp mission models/walk_handover_mission.yaml --out walk_handover/
format: trussmp.mission/1
truss: walk_truss.json
seed: 1
robots:
  - name: transfer
    robot: transfer_robot.yaml
    start: 4
    tasks:
      - {pick: 0.99144, depot: 3}
      - {install: [3, 7]}
      - {release: true}
      - {move: 8}
      - {pick: 0.99144, depot: 4}
      - {handover: assembly}
      - {move: 7}
  - name: assembly
    robot: assembly_robot.yaml
    start: 12
    tasks:
      - {handover: transfer}
      - {install: [20, 13], after: [transfer, 6]}
      - {release: true}
options:
  handover_samples: 60
