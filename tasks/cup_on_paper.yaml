# The paper's task 3: pick a cup and place it on a sheet of paper. Prompts "cup", "paper".
name: cup_on_paper
env_id: LangcompoCupOnPaper-v1
description: Pick the cup and place it upright on the paper.
demonstrator: scripted
slots:
  - {name: cup, categories: [cup], prompt: cup, role: pick, x: [-0.10, 0.06], y: [-0.16, -0.05]}
  - {name: paper, categories: [paper], prompt: paper, role: place, x: [-0.08, 0.06], y: [0.06, 0.15]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 12, transport: 22, lower: 12, release: 8, retreat: 8}
settle_steps: 20
camera: {width: 128, height: 128}
