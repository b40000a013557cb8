# The paper's simulation task Wall Avoidance (easy): reach a goal, passing through an opening in
# each of two walls. The walls run along x at fixed y; a wall slot's x is its opening's centre
# (a line range: corners-first layouts spread four openings along it). The gripper stays closed.
name: wall_avoidance
env_id: LangcompoWallAvoidance-v1
description: Reach the goal through the openings of both walls without touching them.
demonstrator: scripted
instances: instances_paper.yaml
slots:
  - {name: wall_1, categories: [wall], colors: [grey], prompt: grey wall, role: place, x: [-0.08, 0.06], y: [-0.06, -0.06]}
  - {name: wall_2, categories: [wall], colors: [brown], prompt: brown wall, role: place, x: [-0.08, 0.06], y: [0.06, 0.06]}
  - {name: goal, categories: [goal], prompt: goal, role: place, x: [-0.08, 0.06], y: [0.12, 0.17]}
phases: {withdraw: 18, descend: 12, pass_1: 15, shift: 15, pass_2: 15, reach: 15}
settle_steps: 10
# The scene camera: centred on the workspace, 27 degrees off vertical from the front (the walls' sides
# in view), its fov fitting y in [-0.08, 0.2]; chosen on validation scenes against a front view and
# one from straight above (BENCHMARKS.md, Design evidence, "Stock tasks: the scene cameras").
camera: {width: 128, height: 128, eye: [0.24, 0.055, 0.5], target: [-0.01, 0.055, 0.0], fov: 32.0}
# How ours trains on the task: a named recipe (langcompo.pipeline.recipes).
recipe: paper_all_demos
