# A task written as YAML alone (the generic tabletop env, LangcompoTabletop-v1): drop a cylinder into
# a bowl, both over wider ranges than any shipped task's. No recipe: ours trains with the default one.
name: cylinder_in_bowl
env_id: LangcompoTabletop-v1
description: Pick the cylinder and drop it into the bowl.
demonstrator: scripted
slots:
  - {name: cylinder, categories: [cylinder], prompt: cylinder, role: pick, x: [-0.12, 0.08], y: [-0.18, -0.03]}
  - {name: bowl, categories: [bowl], prompt: bowl, role: place, x: [-0.10, 0.08], y: [0.06, 0.16]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 14, transport: 22, lower: 8, release: 8, retreat: 8}
settle_steps: 25
