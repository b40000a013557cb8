# Prompt set of ball_in_box: per task slot (spec order), the default prompt and alternative
# phrasings a user may type (each one the segmentation vocabulary, prompts/vocabulary.yaml, or an
# instance name of tasks/instances.yaml understands), and the multi-object scene that
# `langcompo shell` opens by default (several instances per category, drawn from the unseen split).
task: ball_in_box
slots:
  ball:
    default: ball
    alternatives: [tennis ball, sphere, red ball, blue ball, orange ball, white ball, baseball, round ball]
  box:
    default: box
    alternatives: [container, carton, blue box, green box, grey box, grey tray, crate]
scene:
  - {category: ball, count: 3}
  - {category: box, count: 2}
