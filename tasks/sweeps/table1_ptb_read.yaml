# Table I's pick_to_bowl rows of ours with the spec's current defaults (anchors holding each mask's
# box centre, extent and shape moments; the motion model reading the bowl's box centre alone),
# beside table1_ptb_features.yaml's rows reading the bowl's whole anchor: the same pools, held-out
# demonstrations, seeds and scenes (20 and 50 demonstrations, 3 training seeds, 20 unseen-instance
# scenes, oracle and embedded masks). `langcompo sweep tasks/sweeps/table1_ptb_read.yaml --workers 2`
# (resumable).
name: table1_ptb_read
tasks: [pick_to_bowl]
methods: [ours]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle, embedded]
# The search these jobs ran with, pinned: every object scored at every pixel (no window).
ours:
  search: {window_margin: null}
