# Table I's pick_to_bowl rows of ours with anchors holding each mask's box centre, extent and shape
# moments, the motion model reading both whole, beside table1_anchored.yaml's rows of the box centres
# alone: the same pools, held-out demonstrations, seeds and scenes (20 and 50 demonstrations, 3
# training seeds, 20 unseen-instance scenes, oracle and embedded masks).
# `langcompo sweep tasks/sweeps/table1_ptb_features.yaml --workers 2` (resumable).
name: table1_ptb_features
tasks: [pick_to_bowl]
methods: [ours]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle, embedded]
# The bowl's whole anchor these jobs read, pinned (pick_to_bowl's spec reads its box centre alone:
# table1_ptb_read.yaml).
# The search these jobs ran with (every pixel scored), pinned.
ours:
  search: {window_margin: null}
  inputs: {read: {"*": [centre, extent, shape]}}
