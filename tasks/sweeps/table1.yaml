# The paper's Table I on our five ManiSkill tasks: every method at a low and a high data regime,
# trained on training instances, MED on 10 unseen-instance demonstrations, success on 20
# unseen-instance scenes, 3 training seeds.  `langcompo sweep tasks/sweeps/table1.yaml`
# (add `--dino PATH` for DINO-FiLM with local DINOv2 weights; `--task NAME` runs one task at a time).
name: table1
tasks: [ball_in_box, cup_on_paper, pick_to_bowl, pick_cube, stack_cube]
methods: [ours, ours_no_gating, cnn_film, cnn_cnmp, diffusion_policy]
train_sizes: [20, 50]
seeds: [0, 1, 2]
episodes: 20
heldout: 10
segmenters: [oracle, embedded]
# The latent relabeling these jobs ran with, pinned: L = 2 candidates per demonstration (the inference
# search's). `langcompo train` keeps pipeline.RELABEL_CANDIDATES = 8 (table1_relabel8.yaml measures
# ours with it on pick_to_bowl); re-measuring every job of ours at L = 8 takes about 3.5 hours here.
# Their search scored every pixel (the anchored recipes window it now), pinned too.
ours:
  search: {relabel_candidates: null, relabel_threshold: null, window_margin: null}
