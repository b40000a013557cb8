# The paper's task 4 (3-D): open the drawer by its handle, pick the carton box from the open
# compartment beside the drawer and place it in the drawer. The drawer slot's x is the drawer's
# position: closed at the top of its range (the cabinet's front face), the initial opening is
# x_max - x. The box's position varies in the compartment. Demonstrations are 6-DoF: the gripper
# turns from top-down to a horizontal front grasp for the handle and back for the box.
name: box_in_drawer
env_id: LangcompoBoxInDrawer-v1
description: Open the drawer, pick the box and place it in the drawer.
demonstrator: scripted
instances: instances_drawer.yaml
slots:
  - {name: drawer, categories: [cabinet], prompt: drawer, role: place, x: [-0.04, 0.02], y: [0.08, 0.08]}
  - {name: box, categories: [carton], prompt: box, role: pick, x: [0.097, 0.150], y: [-0.16, -0.07]}
phases: {withdraw: 12, orient: 25, approach_handle: 15, grasp_handle: 8, pull: 25, release_handle: 8, back_off: 12, rise: 20,
         approach_box: 25, descend: 20, grasp: 8, lift: 15, transport: 25, lower: 15, release: 8, retreat: 10}
settle_steps: 25
# Executor steps a piece holds its last pose before the gripper acts (2-D tasks: the default 4).
# The demonstrations record the TCP as the pd_ee_pose controller moved it, which lags the
# demonstrator's targets, and executing those poses lags once more, so the TCP stops short of the
# handle. Holding lets it converge onto the predicted grasp pose (BENCHMARKS.md, Design evidence,
# "box_in_drawer").
hold_steps: 25
camera: {width: 128, height: 128, eye: [-0.24, -0.03, 0.62], target: [0.05, -0.03, 0.02], fov: 50.0}
# Depth scans (robot hidden) fused into one world-frame point cloud; the distance field's grid
# covers lo..hi; occupancy = distance < epsilon.
scan:
  width: 128
  height: 128
  fov: 60.0
  cameras:
    - {eye: [-0.50, -0.02, 0.50], target: [0.0, -0.02, 0.05]}
    - {eye: [-0.22, 0.55, 0.40], target: [0.0, -0.02, 0.05]}
    - {eye: [-0.22, -0.62, 0.40], target: [0.0, -0.02, 0.05]}
    - {eye: [0.06, -0.03, 0.80], target: [0.0, -0.02, 0.0]}
  lo: [-0.24, -0.24, -0.02]
  hi: [0.26, 0.20, 0.18]
  voxel_size: 0.008
  epsilon: 0.02
  box_pad: 0.01
