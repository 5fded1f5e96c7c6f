# robocell station file (annotated example) -- see docs/station.md for every key.
# Units: m, s, rad. Keys ending in _deg take degrees instead (give one of the two forms).
# Frames: world = cell floor, z up. A pose is {xyz: [x, y, z], rpy_deg: [roll, pitch, yaw]}
# (or rpy in rad, or quat_wxyz); roll/pitch/yaw rotate about the fixed x, y, z axes.
name: example-2r
description: Two ABB IRB 2400 welding studs on a plate held by a fixture.

requirements:
  clearance_robot_robot: 0.02    # m, minimum distance between two robots (incl. tools)
  clearance_robot_env: 0.01      # m, minimum distance robot/tool to the environment
  sync_stop_time: 0.15           # s, stop + restart of a robot waiting for a signal
  sync_comm_time: 0.05           # s, PLC communication per synchronization point

tools:                           # named tools, used by the robots below
  stud_gun:
    tcp: {xyz: [0.0, 0.0, 0.30]} # TCP in the flange frame: 0.30 m out along the flange z axis
    # Collision shapes in the flange frame. The kinematics wraps each in a capsule (a cylinder's
    # capsule reaches `radius` beyond its ends): these start at the flange (behind it they would
    # touch the wrist) and stop 4 cm short of the TCP: the stud and chuck, which touch the part
    # by design, are not modelled.
    shapes:
      - {kind: cylinder, radius: 0.04, length: 0.18, pose: {xyz: [0, 0, 0.13]}}
      - {kind: box, size: [0.06, 0.05, 0.08], pose: {xyz: [0.07, 0, 0.12]}}
robots:
  - name: R1
    model: abb_irb2400           # catalog name (`robocell robots`) or a URDF path
    base: {xyz: [0.0, -1.05, 0.0], rpy_deg: [0, 0, 90]}   # base frame in the world
    tool: stud_gun
    home_deg: [0, -50, 40, 0, 30, 0]  # degrees (`home`: rad); default: the catalog home
    # Optional, default from the catalog (tighter limits are allowed):
    # q_min_deg / q_max_deg: joint limits; qd_max_deg: max joint speeds (deg/s);
    # qdd_max_deg: max joint accelerations (deg/s^2)
    q_min_deg: [-180, -95, -60, -199, -120, -399]
    q_max_deg: [180, 105, 65, 199, 120, 399]
  - name: R2
    model: abb_irb2400
    base: {xyz: [0.0, 1.05, 0.0], rpy_deg: [0, 0, -90]}
    tool: stud_gun
    home_deg: [0, -50, 40, 0, 30, 0]

environment:                     # static obstacles, poses in the world frame
  - {name: floor, kind: box, size: [4.0, 4.0, 0.02], pose: {xyz: [0, 0, -0.03]}, role: floor}
  - {name: table, kind: box, size: [1.0, 0.6, 0.85], pose: {xyz: [0, 0, 0.425]}, role: fixture}
  - {name: plate, kind: box, size: [0.8, 0.5, 0.02], pose: {xyz: [0, 0, 0.86]}, role: part}
  - {name: clamp1, kind: box, size: [0.06, 0.06, 0.10], pose: {xyz: [-0.36, 0.21, 0.92]}, role: clamp}
  - {name: post, kind: cylinder, radius: 0.05, length: 1.6, pose: {xyz: [1.2, 0, 0.8]}}
  # - {name: jig, kind: mesh, file: jig.stl, scale: 0.001, pose: {xyz: [0, 0, 0]}}  # STL/OBJ/GLB

task_defaults:                   # applied to the inline tasks below unless they set the key
  process_time: 1.5              # s (or per robot: {R1: 1.4, "*": 1.6}; "*" = any other robot)
  rot_range_deg: [-180, 180]     # free rotation of the tool about its axis
  rot_step_deg: 45               # sampling step of that rotation

tasks:
  - name: S01
    position: [-0.15, -0.1, 0.87] # TCP position (world), m
    approach: [0, 0, -1]         # tool pointing direction (into the surface)
  - name: S02
    position: [0.0, 0.10, 0.87]
    normal: [0, 0, 1]            # or: outward surface normal (approach = -normal)
    process_time: {R1: 1.2, R2: 1.8}
  - name: S03
    position: [0.15, 0.0, 0.87]
    approach: [0, 0, -1]
    allowed_robots: [R2]         # only R2 may do this one
    rot_range_deg: [-90, 90]
    rot_step_deg: 30
  - name: S04
    frame: {xyz: [0.0, -0.15, 0.87], rpy_deg: [180, 0, 0]}   # full frame: z = approach
    group: left
  - name: S05
    position: [0.3, -0.15, 0.87]
    approach: [0, 0, -1]

task_files:                      # CSV task lists, as weld points come out of CAD
  - file: studs.csv              # lines name,x,y,z,nx,ny,nz[,process_time]
    scale: 0.001                 # the CSV is in mm
    vector: normal               # nx,ny,nz are surface normals ("approach" is the default)
    defaults: {process_time: 1.8, rot_range_deg: [-180, 180], rot_step_deg: 45}

precedences:
  - {before: S01, after: S02}                    # S01 finishes before S02 starts
  - {before: S04, after: C01, same_robot: true}  # and both by the same robot
