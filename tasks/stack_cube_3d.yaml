# ManiSkill's StackCube-v1 (the same env, slots, ranges, demonstrator and phases as stack_cube) learnt
# on the toolkit's 3-D occupancy path instead of images: four depth cameras (robot hidden) fused
# into a signed distance field on a 6 mm grid over both cubes' ranges, and a mixture of occupancy
# fields over xyz as the scene model. Occupancy
# is distance < 1 cm (box_in_drawer's 2 cm doubles a 4 cm cube).
# Measured against stack_cube's images on Table I's scenes: README "ManiSkill's own tasks", BENCHMARKS.md
# "Stock tasks on the 3-D occupancy path".
name: stack_cube_3d
env_id: LangcompoStackCube-v1
description: ManiSkill StackCube-v1 - stack the red cube on the green cube (3-D scans).
demonstrator: mplib
slots:
  - {name: cube_a, categories: [cube], prompt: red cube, role: pick, x: [-0.1, 0.1], y: [-0.2, 0.2], yaw: [-0.785398, 0.785398]}
  - {name: cube_b, categories: [cube], prompt: green cube, role: place, x: [-0.1, 0.1], y: [-0.2, 0.2], yaw: [-0.785398, 0.785398]}
phases: {reach: 20, grasp: 12, close: 6, lift: 12, align: 24, open: 6}
settle_steps: 10
camera: {width: 128, height: 128, eye: [0.32, 0.0, 0.55], target: [-0.03, 0.0, 0.0], fov: 58.0}
scan:
  width: 128
  height: 128
  fov: 60.0
  cameras:
    - {eye: [0.45, 0.0, 0.40], target: [0.0, 0.0, 0.0]}
    - {eye: [0.0, 0.60, 0.35], target: [0.0, 0.0, 0.0]}
    - {eye: [0.0, -0.60, 0.35], target: [0.0, 0.0, 0.0]}
    - {eye: [0.05, 0.0, 0.80], target: [0.0, 0.0, 0.0]}
  lo: [-0.14, -0.24, -0.02]
  hi: [0.14, 0.24, 0.08]
  voxel_size: 0.006
  epsilon: 0.01
  box_pad: 0.01
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: scan_centres
