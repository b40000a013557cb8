# Table I on ManiSkill's own PickCube-v1 and StackCube-v1 with the current stock specs (their scene
# cameras, boundary layouts over the goal's height and the cubes' yaw, and their recipes,
# centres and moments: anchored states, PickCube's extents, the motion model reading the anchors alone): every
# method at 20 and 50 demonstrations, MED on 10 unseen-instance demonstrations, success on 20 unseen
# scenes, 3 training seeds, oracle masks (the shipped embedded segmenter is measured apart).
# `langcompo sweep tasks/sweeps/stock_table1.yaml --task pick_cube` (resumable).
name: stock_table1
tasks: [pick_cube, stack_cube]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
# The search (every pixel scored) and the single motion model these jobs ran with, pinned (PickCube's spec searches
# lighter, with the same trajectories, and trains two motion models: stock_table1_ensemble.yaml).
ours:
  search: {num_samples: 64, refine_steps: 20, window_margin: null}
  motion: {members: 1}
