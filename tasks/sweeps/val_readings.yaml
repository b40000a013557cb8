# The paper's reading (ours_paper) and Keypoint MP on the validation scenes 1000-1019 of
# val_anchored_latents.yaml, training seed 0 (a sweep's ours: layer would apply to them too, so they have
# their own file). `langcompo sweep tasks/sweeps/val_readings.yaml`
name: val_readings
tasks: [cup_stacking, cube_stacking]
methods: [ours_paper, keypoint_mp]
train_sizes: {cup_stacking: [20], cube_stacking: [30]}
pool: {cup_stacking: 20, cube_stacking: 30}
seeds: [0]
episodes: 20
episode_seed: 1000
heldout: 10
segmenters: [oracle]
