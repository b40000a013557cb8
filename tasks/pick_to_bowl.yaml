# The paper's task 1, multi-object: several tabletop objects and a bowl; the prompt names the
# object to pick into the bowl. The target's category varies between demonstrations.
name: pick_to_bowl
env_id: LangcompoPickToBowl-v1
description: Pick the prompted object and drop it into the bowl.
demonstrator: scripted
slots:
  - {name: object, categories: [cube, ball, cylinder], prompt: cube, role: pick, x: [-0.10, 0.04], y: [-0.16, -0.06]}
  - {name: bowl, categories: [bowl], prompt: bowl, role: place, x: [-0.06, 0.04], y: [0.08, 0.14]}
distractors: 2
distractor_categories: [cube, ball, cylinder]
phases: {approach: 20, descend: 12, grasp: 8, lift: 14, transport: 22, lower: 8, release: 8, retreat: 8}
settle_steps: 25
camera: {width: 128, height: 128}
# Anchored object frames, the motion model reading both objects by their anchors alone (not the
# latents, which put the grasp off where the image barely constrains them), trained on all 20
# demonstrations. The anchors also hold each mask's extent and shape moments (as PickCube's), read
# under training noise of half their spread on the moments (numbers 11-14): the pick object's
# category sets its grasp height, and a box centre alone mixes that height with the distance from
# the camera. The bowl is read by its box centre alone (`inputs.read.bowl: [centre]`): its
# extent and moments change with unseen bowls. Chosen on validation scenes and held-out
# demonstrations (BENCHMARKS.md, Design evidence, "ball_in_box, PlaceSphere, pick_to_bowl").
training:
  scene_model: {anchored: true, anchor_extent: true, anchor_shape: true}
  motion: {val_fraction: 0.0, input_noise: 0.5}
  inputs: {read: {object: [centre, extent, shape], bowl: [centre]}, noise: {"*": [shape]}}
