# The paper's Table I on its four simulation tasks: each task at its Low and High demonstration
# regimes (Wall Avoidance 10 / 30, Incline Pick-and-Place 20 / 50, Cup Stacking 20 / 50, Cube
# Stacking 30 / 100), 3 training seeds, MED on 10 unseen-instance demonstrations, success on 20
# unseen-instance scenes. `langcompo sweep tasks/sweeps/paper_table1.yaml` (resumable;
# `--report-only` renders it, with the paper's number beside ours in every cell, and the data
# efficiency figure of the four tasks, report/paper_data_efficiency.png).
# Each task's training pool holds its High size. Ours / ours w/o gating run at High too (the paper
# reports them at Low only: 24 of this manifest's 123 jobs are extra). NFMP (Grid) trains on the
# 3^4 = 81 grid of Wall Avoidance's task parameters, on that task only, as in the paper. DINO-FiLM
# (no local weights) is not among the methods.
# The baselines train at least 960 passes over their training set (`baseline_passes`): their
# max_steps are sized for 50 demonstrations, too few passes at the High sizes (BENCHMARKS.md, Design
# evidence, "The baselines' training budget").
name: paper_table1
baseline_passes: 960
tasks: [wall_avoidance, incline_pick_place, cup_stacking, cube_stacking]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy, nfmp]
grid_tasks: [wall_avoidance]
train_sizes:
  wall_avoidance: [10, 30]
  incline_pick_place: [20, 50]
  cup_stacking: [20, 50]
  cube_stacking: [30, 100]
pool:
  wall_avoidance: 30
  incline_pick_place: 50
  cup_stacking: 50
  cube_stacking: 100
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle]
