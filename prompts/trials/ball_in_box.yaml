# Scripted multi-object trials for ball_in_box (the paper's multi-object, language-conditioned
# setting of Task 2, Sec. V-B): 5 scenes x 3 steps, unseen instances only (tasks/instances.yaml).
# Each scene holds three balls and three boxes; each step names one ball and one box, and the scene
# carries on from the previous step (a ball placed in step 1 stays in its box).
#
# Format (full description: langcompo/trial.py):
#   task, model (optional run folder; `--model` overrides), segmenter (optional), seed, split,
#   scenes: each {seed (optional), objects: [{instance: ID[, x, y]} | {category: C, count: K}],
#                 steps: [[prompt per task slot, in slot order: ball, box], ...]}
# Objects without x, y are placed by the scene's seed inside the task's slot ranges, without overlap.
#
# Run: langcompo trial prompts/trials/ball_in_box.yaml --model RUN [--segmenter oracle] [--out DIR]
task: ball_in_box
segmenter: oracle
seed: 100
split: unseen
scenes:
  - objects:
      - {instance: red_ball}
      - {instance: blue_ball}
      - {instance: baseball}
      - {instance: blue_box}
      - {instance: green_box}
      - {instance: grey_tray}
    steps:
      - [red ball, blue box]
      - [blue ball, green box]
      - [baseball, grey tray]
  - objects:
      - {instance: orange_ball}
      - {instance: red_ball}
      - {instance: blue_ball}
      - {instance: grey_tray}
      - {instance: green_box}
      - {instance: blue_box}
    steps:
      - [orange ball, grey tray]
      - [red ball, green box]
      - [blue ball, blue box]
  - objects:
      - {instance: baseball, x: -0.02, y: -0.10}
      - {instance: orange_ball}
      - {instance: blue_ball}
      - {instance: blue_box, x: -0.07, y: 0.11}
      - {instance: grey_tray}
      - {instance: green_box}
    steps:
      - [white ball, blue box]
      - [orange ball, grey box]
      - [blue ball, green container]
  - objects:
      - {instance: red_ball}
      - {instance: orange_ball}
      - {instance: baseball}
      - {instance: green_box}
      - {instance: blue_box}
      - {instance: grey_tray}
    steps:
      - [baseball, green box]
      - [red ball, blue box]
      - [orange ball, grey tray]
  - objects:
      - {instance: blue_ball}
      - {instance: baseball}
      - {instance: red_ball}
      - {instance: grey_tray}
      - {instance: green_box}
      - {instance: blue_box}
    steps:
      - [blue ball, grey tray]
      - [white ball, green box]
      - [red sphere, blue box]
