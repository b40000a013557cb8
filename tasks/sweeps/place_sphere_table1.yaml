# Table I on ManiSkill's own PlaceSphere-v1 with its stock spec (the scene camera, the boundary
# layouts over both objects' ranges, and its recipe, centres: anchored states, the motion model
# reading both objects' box centres alone): every method at 20 and 50 demonstrations, MED on 10
# unseen-instance demonstrations, success on 20 unseen scenes, 3 training seeds, oracle masks (the
# shipped embedded segmenter never saw ManiSkill's bin). The same protocol as stock_table1.yaml.
# `langcompo sweep tasks/sweeps/place_sphere_table1.yaml --workers 2` (resumable).
name: place_sphere_table1
tasks: [place_sphere]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
# The search these jobs ran with, pinned: every object scored at every pixel (no window).
ours:
  search: {window_margin: null}
