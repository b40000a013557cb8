# ManiSkill's PlaceSphere-v1 (its own success: the sphere resting in the shallow bin, gripper open,
# robot static), with the scene camera. Ranges are ManiSkill's draws: the sphere in
# [-0.1, -0.05] x [-0.1, 0.1], the bin in [0, 0.1] x [-0.1, 0.1]; neither is turned. The bin slot
# takes the cube category only for the layouts' spacing (a 5 cm square, like a cube's footprint).
# Phases follow ManiSkill's motion-planning solution (reach, grasp, close, lift, align over the
# bin, open), each planned move resampled to a fixed number of steps.
name: place_sphere
env_id: LangcompoPlaceSphere-v1
description: ManiSkill PlaceSphere-v1 - place the blue sphere into the shallow bin.
demonstrator: mplib
slots:
  - {name: sphere, categories: [ball], prompt: blue sphere, role: pick, x: [-0.1, -0.05], y: [-0.1, 0.1]}
  - {name: bin, categories: [cube], prompt: bin, role: place, x: [0.0, 0.1], y: [-0.1, 0.1]}
phases: {reach: 20, grasp: 12, close: 6, lift: 12, align: 24, open: 6}
settle_steps: 10
camera: {width: 128, height: 128}
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: centres
