# Ours on tasks written as YAML alone (tasks/examples/: the generic tabletop env, no recipe), trained
# with the default recipe as a new user would: 20 demonstrations, 3 training seeds, MED on 10
# unseen-instance demonstrations, success on 20 unseen-instance scenes (seeds 100-119), with ground-truth
# masks and with the shipped embedded segmenter at test time.
# `LANGCOMPO_TASKS_PATH=tasks/examples langcompo sweep tasks/sweeps/untuned.yaml --workers 2` (resumable).
name: untuned
tasks: [cup_in_box, cylinder_in_bowl, cube_on_paper, cylinder_in_box_clutter]
methods: [ours]
train_sizes: [20]
pool: 20
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle, embedded]
