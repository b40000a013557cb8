# ManiSkill's PickCube-v1 (the same env, slots, ranges, demonstrator and phases as pick_cube) learnt
# on the toolkit's 3-D occupancy path instead of images: each scene is scanned by four depth cameras
# (robot hidden) fused into a signed distance field on a 6 mm grid over the cube's and the goal's
# ranges, and the scene model is a mixture of occupancy fields over xyz. The goal in the air is a sphere in the scan, its height a position
# on the grid. Occupancy is distance < 1 cm (box_in_drawer's 2 cm doubles a 4 cm cube).
# Measured against pick_cube's images on Table I's scenes: README "ManiSkill's own tasks", BENCHMARKS.md
# "Stock tasks on the 3-D occupancy path".
name: pick_cube_3d
env_id: LangcompoPickCube-v1
description: ManiSkill PickCube-v1 - pick the red cube and move it to the green goal marker (3-D scans).
demonstrator: mplib
slots:
  - {name: cube, categories: [cube], prompt: cube, role: pick, x: [-0.1, 0.1], y: [-0.1, 0.1], yaw: [-0.785398, 0.785398]}
  - {name: goal, categories: [ball], prompt: green sphere, role: place, x: [-0.1, 0.1], y: [-0.1, 0.1], z: [0.02, 0.32]}
phases: {reach: 20, grasp: 12, close: 6, move: 30}
settle_steps: 10
camera: {width: 128, height: 128, eye: [0.42, 0.0, 0.52], target: [-0.02, 0.0, 0.12], fov: 50.0}
scan:
  width: 128
  height: 128
  fov: 60.0
  cameras:
    - {eye: [0.45, 0.0, 0.45], target: [0.0, 0.0, 0.12]}
    - {eye: [0.0, 0.55, 0.40], target: [0.0, 0.0, 0.12]}
    - {eye: [0.0, -0.55, 0.40], target: [0.0, 0.0, 0.12]}
    - {eye: [0.05, 0.0, 0.85], target: [0.0, 0.0, 0.0]}
  lo: [-0.14, -0.14, -0.02]
  hi: [0.14, 0.14, 0.37]
  voxel_size: 0.006
  epsilon: 0.01
  box_pad: 0.01
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: scan_centres
