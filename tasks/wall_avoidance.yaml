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
# The scene camera: centred on the workspace, 27 degrees off vertical from the front, its fov fitting
# y in [-0.08, 0.2]. On validation scenes (bench/stock_camera.py, BENCHMARKS.md "The paper's simulation
# tasks") ours at 10 demonstrations reached 16/20 with it against 11/20 from the first default's
# front view (eye [0.22, 0, 0.55], fov 50) and 13/20 from straight above.
camera: {width: 128, height: 128, eye: [0.24, 0.055, 0.5], target: [-0.01, 0.055, 0.0], fov: 32.0}
# The motion model learns from all 10 demonstrations for its 2000 steps. The default early-stopping
# split (val_fraction 0.15) held 2 of the 10 out and stopped at step 1200-2000 (best 700-1700); on 20
# validation scenes (bench/wall_motion.py, the same scene models, 3 training seeds) success rose from
# 0.65 +- 0.21 to 0.95 +- 0.04 and the held-out MED fell from 0.67 to 0.17 cm (BENCHMARKS.md).
training: {motion: {val_fraction: 0.0}}
