# Table I's "ours" rows for pick_to_bowl with the current default relabeling (L = 8 candidates per
# demonstration, pipeline.RELABEL_CANDIDATES), next to table1.yaml's L = 2 measurement: the same
# data, seeds, held-out demonstrations and scenes.  `langcompo sweep tasks/sweeps/table1_relabel8.yaml`
name: table1_relabel8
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
