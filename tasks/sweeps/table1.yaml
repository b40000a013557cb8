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
# Latent relabeling as it ran when this sweep was measured: L = 2 candidates per demonstration
# (the inference search's), not pipeline.RELABEL_CANDIDATES = 8, which came later and is what
# `langcompo train` uses. Re-measuring ours at L = 8 takes about 3.5 hours of this CPU.
ours:
  search: {relabel_candidates: null, relabel_threshold: null}
