# The latents and the anchors read together: ours anchored at each mask's box centre with its extent and
# shape moments, the motion model reading each object's whole state (latent z_i, then the anchor), input
# noise on the moments, trained on every demonstration; on validation scenes 1000-1019, training seed 0,
# beside val_readings.yaml (the paper's reading and Keypoint MP on the same scenes).
# `langcompo sweep tasks/sweeps/val_anchored_latents.yaml`
name: val_anchored_latents
tasks: [cup_stacking, cube_stacking]
methods: [ours]
train_sizes: {cup_stacking: [20], cube_stacking: [30]}
pool: {cup_stacking: 20, cube_stacking: 30}
seeds: [0]
episodes: 20
episode_seed: 1000
heldout: 10
segmenters: [oracle]
ours:
  scene_model: {anchored: true, anchor_extent: true, anchor_shape: true}
  motion: {val_fraction: 0.0, input_noise: 0.5}
  inputs: {noise: {"*": [shape]}}
  search: {window_margin: 0.5}
