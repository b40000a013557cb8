# ManiSkill's StackCube-v1 (its own success: red cube A on green cube B, released, static),
# with the scene camera. Phases follow ManiSkill's motion-planning solution, each planned move
# resampled to a fixed number of steps.
name: stack_cube
env_id: LangcompoStackCube-v1
description: ManiSkill StackCube-v1 - stack the red cube on the green cube.
demonstrator: mplib
slots:
# Both cubes turn uniformly in ManiSkill (every 90 degrees the same cube: +-45 covers it).
  - {name: cube_a, categories: [cube], prompt: red cube, role: pick, x: [-0.1, 0.1], y: [-0.2, 0.2], yaw: [-0.785398, 0.785398]}
  - {name: cube_b, categories: [cube], prompt: green cube, role: place, x: [-0.1, 0.1], y: [-0.2, 0.2], yaw: [-0.785398, 0.785398]}
phases: {reach: 20, grasp: 12, close: 6, lift: 12, align: 24, open: 6}
settle_steps: 10
# Pulled back and widened from the 128x128 front view (eye 0.28, 0, 0.50; fov 48), which cuts the cubes
# at y = +-0.2 (the training corners) in half at the image edge. On 25 validation scenes at 20 demos
# (bench/stock_camera.py, BENCHMARKS.md "Stock tasks: scene camera"): MED 7.97 cm, 1/25, cube A lost
# by the search in 7 scenes, against 8.98 cm, 0/25, 17 for the front view and 9.62 cm for a top view.
camera: {width: 128, height: 128, eye: [0.32, 0.0, 0.55], target: [-0.03, 0.0, 0.0], fov: 58.0}
# Anchored object frames, the motion model reading the anchors (the masks' box centres) alone, trained
# on all 20 demonstrations (no validation split: holding 3 of the boundary layouts out left seeds 1
# and 2 missing the held-out ends by 1.7-1.8 cm against 0.6-0.8 cm). Chosen on 25 validation scenes
# and held-out demonstrations (BENCHMARKS.md "Stock tasks: what the motion model reads").
training: {scene_model: {anchored: true}, motion: {val_fraction: 0.0, model: {read_from: [8]}}}
