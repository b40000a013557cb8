# Prompt set of cup_on_paper: per task slot (spec order), the default prompt and alternative
# phrasings a user may type (each one the segmentation vocabulary, prompts/vocabulary.yaml, or an
# instance name of tasks/instances.yaml understands), and the multi-object scene that
# `langcompo shell` opens by default (several instances per category, drawn from the unseen split).
task: cup_on_paper
slots:
  cup:
    default: cup
    alternatives: [mug, glass cup, red mug, blue mug, coffee cup, light blue glass]
  paper:
    default: paper
    alternatives: [rectangle paper, sheet of paper, card, playing card, red paper, yellow paper, cream card]
scene:
  - {category: cup, count: 3}
  - {category: paper, count: 2}
