# The paper's robustness study on Cube Stacking (the end of its Sec. V-A): 3 of its 30
# demonstrations with incomplete masks, and every demonstration warped in time within its phases
# (the paper: MED 2.03 cm, success about 0.90 under warping). Ours at the paper's Low size (30),
# from the same 100-demonstration pool as tasks/sweeps/paper_table1.yaml.
# `langcompo sweep tasks/sweeps/paper_robustness.yaml` (resumable; `--report-only` renders it).
name: paper_robustness
tasks: [cube_stacking]
methods: [ours]
train_sizes: []  # the plain jobs are Table I's (tasks/sweeps/paper_table1.yaml)
pool: 100
seeds: [0, 1, 2]
variants: [incomplete_masks, temporal_warp]
robustness_size: 30
incomplete_k: 3
warp_strength: 0.5
episodes: 20
heldout: 10
segmenters: [oracle]
