# The paper's task 2: pick a ball and place it in a container. Prompts "ball", "box".
name: ball_in_box
env_id: LangcompoBallInBox-v1
description: Pick the ball and place it in the box.
demonstrator: scripted
slots:
  - {name: ball, categories: [ball], prompt: ball, role: pick, x: [-0.10, 0.06], y: [-0.16, -0.04]}
  - {name: box, categories: [box], prompt: box, role: place, x: [-0.08, 0.06], y: [0.06, 0.16]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 12, transport: 22, lower: 10, release: 8, retreat: 8}
settle_steps: 20
camera: {width: 128, height: 128}
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: centres
