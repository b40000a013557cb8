# ManiSkill's PickCube-v1 and StackCube-v1 on the toolkit's 3-D occupancy path (tasks/pick_cube_3d.yaml,
# tasks/stack_cube_3d.yaml: four depth cameras, occupancy fields over xyz) with VolumePipelineConfig's
# defaults (box_in_drawer's: unanchored fields, the motion model reading the latents, 64 convex mixes
# of the demonstrations, pinned below; the specs train anchored: stock_table1_3d_anchored.yaml),
# ours alone, on the same
# layouts, training seeds, held-out layouts and scenes as stock_table1.yaml's image rows (20
# demonstrations, 3 training seeds, 20 scenes drawn from seeds 100-119). The baselines see images and
# are stock_table1.yaml's. `langcompo sweep tasks/sweeps/stock_table1_3d.yaml --workers 2` (resumable).
name: stock_table1_3d
tasks: [pick_cube_3d, stack_cube_3d]
methods: [ours]
train_sizes: [20]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
ours:
  scene_model: {anchored: false}
  inputs: {read: {"*": [latent]}}
  mix_demos: 64
  search: {num_samples: 64, refine_steps: 20}
