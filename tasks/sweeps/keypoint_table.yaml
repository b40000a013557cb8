# What the neural field adds: ours (each task's recipe), the paper's reading (ours_paper) and Keypoint MP
# (keypoint_mp: the same temporal mixture of experts on the masks' box centres, extents and shape moments,
# no neural field) on the tasks, pools, held-out demonstrations and scenes of language_table.yaml, whose
# finished jobs of ours it adopts: the paper's four tasks at their Low sizes and ManiSkill's three stock
# tasks at 20 demonstrations, 3 training seeds, MED on 10 unseen-instance demonstrations, success on 20
# unseen-instance scenes (seeds 100-119), oracle masks.
# `langcompo sweep tasks/sweeps/keypoint_table.yaml --workers 2` (resumable; `--method keypoint_mp` runs
# one method).
name: keypoint_table
tasks: [cube_stacking, pick_cube, stack_cube, place_sphere, cup_stacking, incline_pick_place, wall_avoidance]
methods: [ours, ours_paper, keypoint_mp]
train_sizes:
  cube_stacking: [30]
  pick_cube: [20]
  stack_cube: [20]
  place_sphere: [20]
  cup_stacking: [20]
  incline_pick_place: [20]
  wall_avoidance: [10]
pool:
  cube_stacking: 30
  pick_cube: 20
  stack_cube: 20
  place_sphere: 20
  cup_stacking: 20
  incline_pick_place: 20
  wall_avoidance: 10
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
reuse: [runs/sweeps/language_table]
# The search these jobs ran with, pinned: every object scored at every pixel (no window).
ours:
  search: {window_margin: null}
