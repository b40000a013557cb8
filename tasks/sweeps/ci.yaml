# A CI-size table1 (tests/evaluate/test_sweep_e2e.py): every method on ball_in_box with tiny
# models, 3 demonstrations, 2 held-out demonstrations and 1 executed scene per job. The numbers
# mean nothing; the run exercises every stage of the evaluation.
name: ci
tasks: [ball_in_box]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy, dino_film]
train_sizes: [3]
seeds: [0]
pool: 3
episodes: 1
heldout: 2
segmenters: [oracle]
variants: [none, distractors]
robustness_size: 3
ours:
  scene_train:
    background: {steps: 80, batch_size: 1024}
    objects: {steps: 80, batch_size: 1024}
    joint: {steps: 40, batch_size: 1024}
  search: {num_samples: 8, refine_steps: 3, max_corners: 3}
  motion: {max_steps: 60}
baselines:
  cnn_film: {max_steps: 30, encoder: {image_size: 32, channels: [8, 8, 16], feature_dim: 16}}
  cnn_cnmp: {max_steps: 30, hidden: 32, rep_dim: 32, encoder: {image_size: 32, channels: [8, 8, 16], feature_dim: 16}}
  diffusion_policy: {max_steps: 30, unet_channels: [16, 32], num_inference_steps: 4, num_samples: 2, encoder: {image_size: 32, channels: [8, 8, 16], feature_dim: 16}}
  dino_film: {max_steps: 30, dino_image_size: 32, head_hidden: 32, feature_dim: 16}
