# The end of the paper's Sec. V-A: 5 of 20 demonstrations with incomplete masks, demonstrations
# warped in time within their phases, and two distractor objects at test time.
# `langcompo sweep tasks/sweeps/robustness.yaml`
name: robustness
tasks: [ball_in_box]
methods: [ours, cnn_film, diffusion_policy]
train_sizes: [20]
seeds: [0, 1, 2]
variants: [none, incomplete_masks, temporal_warp, distractors]
robustness_size: 20
incomplete_k: 5
warp_strength: 0.5
distractors: 2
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
