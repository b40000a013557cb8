# The paper's Table I, Cube Stacking column: its Low (30) and High (100) demonstration regimes, 3 training
# seeds, MED on 10 unseen-instance demonstrations, success on 20 unseen-instance scenes.
# `langcompo sweep tasks/sweeps/paper_table1_cube_stacking.yaml` (resumable; `--report-only` renders it).
# A manifest's train_sizes and methods hold for all its tasks and methods, so each of the paper's
# four tasks has its own manifest (their Low / High sizes differ), and ours / ours w/o gating run
# at High too (the paper reports them at Low only: 6 of this manifest's 30 jobs are extra).
# NFMP (Grid) and DINO-FiLM (no local weights) are not among the methods.
name: paper_table1_cube_stacking
tasks: [cube_stacking]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy]
train_sizes: [30, 100]
pool: 100
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
