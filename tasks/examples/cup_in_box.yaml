# A task written as YAML alone: no env class, no demonstrator code. env_id LangcompoTabletop-v1 is
# the generic tabletop env, which builds the slots from this file; the scripted top-down
# demonstrator records it, and success is the place slot's category rule (in a box) (README "Your
# own data").
name: cup_in_box
env_id: LangcompoTabletop-v1
description: Put the cup in the box.
demonstrator: scripted
slots:
  - {name: cup, categories: [cup], prompt: cup, role: pick, x: [-0.08, 0.04], y: [-0.16, -0.06]}
  - {name: box, categories: [box], prompt: box, role: place, x: [-0.06, 0.04], y: [0.07, 0.14]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 16, transport: 22, lower: 10, release: 8, retreat: 8}
settle_steps: 20
