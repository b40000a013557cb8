# Table I's rows of ours on ball_in_box and pick_to_bowl with their current defaults (the tasks'
# recipes, centres and pick_moments: anchored object frames, the motion model reading the objects' anchors alone),
# beside table1.yaml's rows of the paper's reading: the same pools, held-out demonstrations, seeds
# and scenes (20 and 50 demonstrations, 3 training seeds, 20 unseen-instance scenes, oracle and
# embedded masks). `langcompo sweep tasks/sweeps/table1_anchored.yaml --workers 2` (resumable).
name: table1_anchored
tasks: [ball_in_box, pick_to_bowl]
methods: [ours]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle, embedded]
# The mask features and the search window these jobs ran without, pinned (pick_to_bowl's spec has them:
# table1_ptb_features.yaml and table1_ptb_read.yaml).
ours:
  search: {window_margin: null}
  scene_model: {anchor_extent: false, anchor_shape: false}
  motion: {input_noise: 0.0}
  inputs: {read: {"*": [centre]}, noise: {}}
