# A task written as YAML alone (the generic tabletop env, LangcompoTabletop-v1): set a cube upright on a
# sheet of paper, both over wider ranges than any shipped task's. No recipe: ours trains with the
# default one.
name: cube_on_paper
env_id: LangcompoTabletop-v1
description: Pick the cube and set it on the paper.
demonstrator: scripted
slots:
  - {name: cube, categories: [cube], prompt: cube, role: pick, x: [-0.12, 0.08], y: [-0.18, -0.03]}
  - {name: paper, categories: [paper], prompt: paper, role: place, x: [-0.10, 0.08], y: [0.06, 0.15]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 12, transport: 22, lower: 12, release: 8, retreat: 8}
settle_steps: 20
