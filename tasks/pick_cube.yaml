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
# Anchored object frames whose anchors also hold each object's mask features: its extent in the
# image (log sqrt of its mask's area share, which says how far along the camera ray it is: the goal's
# height) and its mask's four shape moments (which turn with the cube); the motion model reads both
# objects' anchors alone [a_i, e_i, shape_i], not their latents, with training noise of 0.5 of their
# spread on the shape moments (numbers 11-14 of each state); trained on all 20 demonstrations. The
# trajectory does not depend on the search then, only the model masks and the reconstruction do, so
# the search is lighter (32 Dirichlet samples, 10 refinement steps); two motion models (members) from
# two seeds, their mean trajectory generated, steady the motion model's seed. Chosen on validation
# scenes and held-out demonstrations (BENCHMARKS.md, Design evidence, "PickCube: extent, shape
# moments, input noise" and "PickCube: a lighter search, two motion models, one front view").
training:
  scene_model: {anchored: true, anchor_extent: true, anchor_shape: true}
  motion: {val_fraction: 0.0, input_noise: 0.5, members: 2}
  inputs: {read: {"*": [centre, extent, shape]}, noise: {"*": [shape]}}
  search: {num_samples: 32, refine_steps: 10}
