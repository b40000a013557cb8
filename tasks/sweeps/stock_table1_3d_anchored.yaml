# stock_table1_3d.yaml's jobs (PickCube-v1 and StackCube-v1 scanned in 3-D, ours alone, the same
# layouts, seeds, held-out layouts and scenes) with anchored occupancy fields: each expert works in a
# frame at its object's 3-D slot-box centre, and the motion model reads those centres alone (the 3-D
# counterpart of the image tasks' anchored design: a goal in the air is a height on the grid), trained
# on the 20 demonstrations without convex mixes, with the image PickCube's lighter search, spelt out
# below as they ran (the specs search lighter still, with the same trajectories).
# `langcompo sweep tasks/sweeps/stock_table1_3d_anchored.yaml --workers 2` (resumable).
name: stock_table1_3d_anchored
tasks: [pick_cube_3d, stack_cube_3d]
methods: [ours]
train_sizes: [20]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
ours:
  scene_model: {anchored: true}
  inputs: {read: {"*": [centre]}}
  mix_demos: 0
  search: {num_samples: 32, refine_steps: 10}
