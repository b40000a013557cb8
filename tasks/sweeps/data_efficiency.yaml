# MED against training size with success beside it (the paper's Fig. 7) on ball_in_box.
# `langcompo sweep tasks/sweeps/data_efficiency.yaml`
name: data_efficiency
tasks: [ball_in_box]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy]
train_sizes: [5, 10, 20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
# Jobs shared with Table I (same settings) are adopted from its folder, not rerun.
reuse: [runs/sweeps/table1]
# The latent relabeling these jobs ran with, pinned: L = 2 candidates per demonstration (the inference
# search's). `langcompo train` keeps pipeline.RELABEL_CANDIDATES = 8 (table1_relabel8.yaml measures
# ours with it on pick_to_bowl); re-measuring every job of ours at L = 8 takes about 3.5 hours here.
# And the paper's design these jobs measure, pinned against ball_in_box's spec defaults (anchored frames,
# a motion model reading the anchors alone, its search windowed): unanchored experts, the motion model
# reading the latents, every pixel scored.
ours:
  search: {relabel_candidates: null, relabel_threshold: null, window_margin: null}
  scene_model: {anchored: false}
  motion: {val_fraction: 0.15}
  inputs: {read: {"*": [latent]}}
