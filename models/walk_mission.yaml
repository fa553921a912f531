# One robot installs two members and walks between them: the transfer robot on node 8 takes a member
# from a rack at node 12, seats it in strut position 20-13 and lets go, walks to node 4 (through 21),
# takes a second member from a rack at node 3 and seats it in 3-7. The truss planned on is the paper
# truss without those two struts (walk_truss.json); the plan's truss_after.json has both.
# docs/assembly.md, "Task lists executed".
#   trussmp mission models/walk_mission.yaml --out walk_tasks/
format: trussmp.mission/1
truss: walk_truss.json
seed: 1
robots:
  - name: transfer
    robot: transfer_robot.yaml
    start: 8
    tasks:
      - {pick: 0.99144, depot: 12}
      - {install: [20, 13]}
      - {release: true}
      - {move: 4}
      - {pick: 0.99144, depot: 3}
      - {install: [3, 7]}
      - {release: true}
