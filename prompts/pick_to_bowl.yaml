# Prompt set of pick_to_bowl: per task slot (spec order), the default prompt and alternative
# phrasings a user may type (each one the segmentation vocabulary, prompts/vocabulary.yaml, or an
# instance name of tasks/instances.yaml understands), and the multi-object scene that
# `langcompo shell` opens by default (several instances per category, drawn from the unseen split).
task: pick_to_bowl
slots:
  object:
    default: cube
    alternatives: [blue cube, green block, yellow cube, red ball, blue ball, purple can, orange can, cylinder]
  bowl:
    default: bowl
    alternatives: [white bowl, green bowl, dish, soup bowl]
scene:
  - {category: cube, count: 2}
  - {category: ball, count: 1}
  - {category: cylinder, count: 1}
  - {category: bowl, count: 2}
