# ManiSkill's PickCube-v1 (its own success: the cube within 2.5 cm of the goal, robot static),
# with the scene camera. The goal marker is a slot so the image shows where to go.
name: pick_cube
env_id: LangcompoPickCube-v1
description: ManiSkill PickCube-v1 - pick the red cube and move it to the green goal marker.
demonstrator: mplib
slots:
# ManiSkill draws the cube's turn uniformly (a cube repeats every 90 degrees: +-45 covers it) and the
# goal's centre height in [0.02, 0.32] m; the training layouts cover both ranges' corners.
  - {name: cube, categories: [cube], prompt: cube, role: pick, x: [-0.1, 0.1], y: [-0.1, 0.1], yaw: [-0.785398, 0.785398]}
  - {name: goal, categories: [ball], prompt: green sphere, role: place, x: [-0.1, 0.1], y: [-0.1, 0.1], z: [0.02, 0.32]}
phases: {reach: 20, grasp: 12, close: 6, move: 30}
settle_steps: 10
# Raised and pulled back from the 128x128 front view (eye 0.28, 0, 0.50; fov 48) so a goal at the top of
# its range stays in view: with the front view 3 of 20 training layouts hid it (bench/stock_camera.py,
# BENCHMARKS.md "Stock tasks: scene camera").
camera: {width: 128, height: 128, eye: [0.42, 0.0, 0.52], target: [-0.02, 0.0, 0.12], fov: 50.0}
# Anchored object frames; the motion model reads the cube's anchor (its mask's box centre) alone and
# the goal's whole state [z_i, a_i], whose latent carries the height the box centre lacks; trained on
# all 20 demonstrations (no validation split: held-out ends 2.0-2.4 cm against 2.8-4.3 cm). Chosen on
# 25 validation scenes and held-out demonstrations (BENCHMARKS.md "Stock tasks: what the motion model reads").
training: {scene_model: {anchored: true}, motion: {val_fraction: 0.0, model: {read_from: [8, 0]}}}
