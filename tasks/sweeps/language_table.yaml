# Ours with the shipped embedded segmenter beside oracle masks on every 2-D task that table1.yaml does
# not measure with both: the paper's four tasks at their Low sizes and ManiSkill's three stock tasks at
# 20 demonstrations, each spec's own training defaults, 3 training seeds, MED on 10 unseen-instance
# demonstrations, success on 20 unseen-instance scenes (seeds 100-119). Ours is trained on
# ground-truth masks; only the test-time masks differ between the two rows of a job.
# `langcompo sweep tasks/sweeps/language_table.yaml --workers 2` (resumable).
name: language_table
tasks: [cube_stacking, pick_cube, stack_cube, place_sphere, cup_stacking, incline_pick_place, wall_avoidance]
methods: [ours]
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
segmenters: [oracle, embedded]
# The search these jobs ran with, pinned: every object scored at every pixel (no window).
ours:
  search: {window_margin: null}
