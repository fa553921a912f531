# The seed's Sec. 5 as a mission with task lists: the transfer robot walks from node 7 to node 8,
# takes a member from a rack at node 4, hands it over to the assembly robot on node 12, which
# installs it in strut position 20-13 of the paper truss (the top-layer lateral member, 991.44 mm)
# and lets go. The truss planned on is the paper truss without that strut (sec5_truss.json); the
# plan's truss_after.json has it. docs/assembly.md, "Task lists executed".
#   trussmp mission models/sec5_mission.yaml --out sec5_tasks/
format: trussmp.mission/1
truss: sec5_truss.json
seed: 1
robots:
  - name: transfer
    robot: transfer_robot.yaml
    start: 7
    tasks:
      - {move: 8}
      - {pick: 0.99144, depot: 4}
      - {handover: assembly}
  - name: assembly
    robot: assembly_robot.yaml
    start: 12
    tasks:
      - {handover: transfer}
      - {install: [20, 13]}
      - {release: true}
options:
  handover_samples: 60
