# A task written as YAML alone (the generic tabletop env, LangcompoTabletop-v1), three objects: put the
# cylinder in the box while a ball or a cube stands elsewhere on the table. No recipe: ours trains with
# the default one.
name: cylinder_in_box_clutter
env_id: LangcompoTabletop-v1
description: Pick the cylinder and put it in the box; ignore the other object.
demonstrator: scripted
slots:
  - {name: cylinder, categories: [cylinder], prompt: cylinder, role: pick, x: [-0.12, 0.08], y: [-0.18, -0.04]}
  - {name: box, categories: [box], prompt: box, role: place, x: [-0.09, 0.07], y: [0.06, 0.15]}
distractors: 1
distractor_categories: [ball, cube]
phases: {approach: 20, descend: 12, grasp: 8, lift: 16, transport: 22, lower: 10, release: 8, retreat: 8}
settle_steps: 20
