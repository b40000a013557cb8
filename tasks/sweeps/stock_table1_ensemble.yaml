# Table I's PickCube-v1 rows of ours with the spec's current defaults (two motion models, their mean
# trajectory; the lighter search), beside stock_table1.yaml's rows of one motion model: the same
# pools, held-out demonstrations, seeds and scenes (20 and 50 demonstrations, 3 training seeds, 20
# unseen-instance scenes, oracle masks). `langcompo sweep tasks/sweeps/stock_table1_ensemble.yaml
# --workers 2` (resumable).
name: stock_table1_ensemble
tasks: [pick_cube]
methods: [ours, ours_no_gating]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
# The search these jobs ran with, pinned: every object scored at every pixel (no window).
ours:
  search: {window_margin: null}
