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
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: pick_moments
