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
# Raised and pulled back from the default front view so that a goal at the top of its range stays in
# view (BENCHMARKS.md, Design evidence, "Stock tasks: the scene cameras").
camera: {width: 128, height: 128, eye: [0.42, 0.0, 0.52], target: [-0.02, 0.0, 0.12], fov: 50.0}
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: moments
