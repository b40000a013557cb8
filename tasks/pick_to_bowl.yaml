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
# Anchored object frames, the motion model reading both objects by their anchors alone, trained on
# all 20 demonstrations: with the paper's frames and reading the latents, training seed 1 grasped
# balls about 1 cm short (41/50 on validation scenes 1000-1049); reading the masks' box centres it
# scores 49/50 (README, Results). The anchors also hold each mask's extent and shape moments (as
# PickCube's), read under training noise of half their spread on the moments (numbers 11-14): the
# pick object's category sets its grasp height, and a box centre alone mixes that height with the
# distance from the camera. On validation scenes 1000-1049 (training seed 0, embedded segmenter) the
# grasps of cylinders came to 0.42 cm off in xy against 0.96, of balls 0.43 against 0.47
# (`python -m bench.grasp_error`; BENCHMARKS.md "pick_to_bowl's mask features"). The bowl is read by
# its box centre alone (numbers 8-9, `read_to: [15, 10]`): its extent and moments change with unseen
# bowls. On 30 validation demonstrations the held-out ends came to 0.70 cm against 1.57-1.88 reading
# the bowl's whole anchor, the grasps unchanged (0.49-0.50 cm); on validation scenes 1000-1049 both
# succeed 48/50 (BENCHMARKS.md "The bowl's box centre alone").
training:
  scene_model: {anchored: true, anchor_extent: true, anchor_shape: true}
  motion: {val_fraction: 0.0, input_noise: 0.5, noise_from: [11], model: {read_from: [8], read_to: [15, 10]}}
