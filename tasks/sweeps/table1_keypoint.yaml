# Keypoint MP (the `keypoints` recipe: the temporal mixture of experts on the masks' box centres, extents
# and shape moments, no neural field) on Table I's own three tasks: the pools, held-out demonstrations and
# test scenes of table1.yaml (20 of the 50-demonstration pool, MED on 10 unseen-instance demonstrations,
# success on 20 unseen-instance scenes 100-119), 3 training seeds, oracle masks.
# `langcompo sweep tasks/sweeps/table1_keypoint.yaml` (resumable).
name: table1_keypoint
tasks: [ball_in_box, cup_on_paper, pick_to_bowl]
methods: [keypoint_mp]
train_sizes: [20]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
