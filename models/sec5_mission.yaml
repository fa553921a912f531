# The seed's Sec. 5 as a mission with task lists: the transfer robot takes a member from a rack at
# node 4, hands it over to the assembly robot, which installs it in strut position 20-13 of the
# paper truss (the top-layer lateral member, 991.44 mm) and lets go. The paper truss here lacks
# that strut (sec5_truss.json); the plan's truss_after.json has it.
# trussmp mission models/sec5_mission.yaml --out sec5_tasks/
format: trussmp.mission/1
truss: sec5_truss.json
seed: 1
robots:
  - name: transfer
    robot: transfer_robot.yaml
    start: 8
    tasks:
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
