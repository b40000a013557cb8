# The paper's Table I, Wall Avoidance column: its Low (10) and High (30) demonstration regimes, 3 training
# seeds, MED on 10 unseen-instance demonstrations, success on 20 unseen-instance scenes.
# `langcompo sweep tasks/sweeps/paper_table1_wall_avoidance.yaml` (resumable; `--report-only` renders it).
# A manifest's train_sizes and methods hold for all its tasks and methods, so each of the paper's
# four tasks has its own manifest (their Low / High sizes differ), and ours / ours w/o gating run
# at High too (the paper reports them at Low only: 6 of this manifest's 33 jobs are extra).
# NFMP (Grid) trains on the 3^4 = 81-demonstration grid over the task parameters (both openings' x,
# the goal's x and y; data/wall_avoidance_grid_s0.h5, collected by the sweep): 3 jobs at n = 81.
# DINO-FiLM (no local weights) is not among the methods.
name: paper_table1_wall_avoidance
tasks: [wall_avoidance]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy, nfmp]
train_sizes: [10, 30]
pool: 30
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
