# Scripted multi-object trials for cup_on_paper (the paper's multi-object, language-conditioned
# setting of Task 3, Sec. V-B, prompts such as "red paper", "playing card", "glass cup", "mug"):
# 5 scenes x 3 steps, unseen instances only. Each scene holds three cups and three papers; each
# step names one cup and one paper, and the scene carries on from the previous step.
#
# Format (full description: langcompo/trial.py):
#   task, model (optional run folder; `--model` overrides), segmenter (optional), seed, split,
#   scenes: each {seed (optional), objects: [{instance: ID[, x, y]} | {category: C, count: K}],
#                 steps: [[prompt per task slot, in slot order: cup, paper], ...]}
# Objects without x, y are placed by the scene's seed inside the task's slot ranges, without overlap.
#
# Run: langcompo trial prompts/trials/cup_on_paper.yaml --model RUN [--segmenter oracle] [--out DIR]
task: cup_on_paper
segmenter: oracle
seed: 200
split: unseen
scenes:
  - objects:
      - {instance: red_mug}
      - {instance: glass_cup}
      - {instance: blue_mug}
      - {instance: red_paper}
      - {instance: playing_card}
      - {instance: yellow_paper}
    steps:
      - [red mug, red paper]
      - [glass cup, playing card]
      - [blue mug, yellow paper]
  - objects:
      - {instance: glass_cup}
      - {instance: blue_mug}
      - {instance: red_mug}
      - {instance: playing_card}
      - {instance: yellow_paper}
      - {instance: red_paper}
    steps:
      - [glass cup, red paper]
      - [blue mug, playing card]
      - [red mug, yellow paper]
  - objects:
      - {instance: blue_mug}
      - {instance: red_mug}
      - {instance: glass_cup}
      - {instance: yellow_paper}
      - {instance: red_paper}
      - {instance: playing_card}
    steps:
      - [blue mug, red paper]
      - [red cup, yellow paper]
      - [light blue glass, playing card]
  - objects:
      - {instance: red_mug}
      - {instance: blue_mug}
      - {instance: glass_cup}
      - {instance: playing_card}
      - {instance: red_paper}
      - {instance: yellow_paper}
    steps:
      - [blue mug, playing card]
      - [glass cup, yellow sheet of paper]
      - [red mug, red paper]
  - objects:
      - {instance: glass_cup}
      - {instance: red_mug}
      - {instance: blue_mug}
      - {instance: red_paper}
      - {instance: yellow_paper}
      - {instance: playing_card}
    steps:
      - [glass cup, yellow paper]
      - [red coffee cup, playing card]
      - [blue mug, red card]
