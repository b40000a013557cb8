# The paper's simulation task Cup Stacking (medium): put the small cup inside the large one. Both
# cups' sizes vary (instance parameters; train holds both ends of each, in all four pairings).
name: cup_stacking
env_id: LangcompoCupStacking-v1
description: Pick the small red cup and put it inside the large blue cup.
demonstrator: scripted
instances: instances_paper.yaml
slots:
  - {name: small_cup, categories: [cup], colors: [red], prompt: red cup, role: pick, x: [-0.10, 0.04], y: [-0.16, -0.06]}
  - {name: large_cup, categories: [cup], colors: [blue], prompt: blue cup, role: place, x: [-0.08, 0.04], y: [0.07, 0.14]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 15, transport: 22, lower: 12, release: 8, retreat: 8}
settle_steps: 20
camera: {width: 128, height: 128}
