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
# Pulled back and widened from the default front view, which cuts the cubes at y = +-0.2 (the
# training corners) in half at the image edge (BENCHMARKS.md, Design evidence, "Stock tasks: the
# scene cameras").
camera: {width: 128, height: 128, eye: [0.32, 0.0, 0.55], target: [-0.03, 0.0, 0.0], fov: 58.0}
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: centres
