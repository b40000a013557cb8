# Prompt vocabulary for text-grounded segmentation.
#
# Per category: `train` phrasings (the first one is the category's default prompt) are what the
# embedded segmenter is trained on; `held_out` phrasings are never trained on and measure how well
# the frozen sentence encoder carries the network to new wordings. A prompt is an optional colour
# word (or words: "light blue") followed by a phrasing ("red ball"); a bare phrasing means every
# object of the category. Colour names match the sim's instance `color_name`s (tasks/instances.yaml).
# `colours` maps each colour word to a nominal RGB (0-255), used by the synthetic generator and as
# the colour name of ground-truth objects. `confusable` groups categories whose silhouettes look
# alike from the scene camera (flat rectangles; small primitives; round containers): the
# segmenter's fine-tuning stage draws its absent-object prompts from them (hard negatives).
version: 1
categories:
  ball:
    train: [ball, tennis ball, sphere, round ball]
    held_out: [baseball, rubber ball]
  box:
    train: [box, container, carton, crate]
    held_out: [bin, storage box, tray]
  cup:
    train: [cup, mug, glass, coffee cup]
    held_out: [glass cup, tea cup]
  paper:
    train: [paper, sheet of paper, card, rectangle paper]
    held_out: [piece of paper, paper sheet, playing card]
  bowl:
    train: [bowl, dish, soup bowl]
    held_out: [salad bowl, basin]
  cube:
    train: [cube, block, toy block]
    held_out: [wooden block, small cube]
  cylinder:
    train: [cylinder, can, tin can]
    held_out: [soda can, tube]
  # The fixtures and objects of the paper's tasks and box_in_drawer (langcompo.sim.objects).
  wall:
    train: [wall, barrier, fence]
    held_out: [partition, divider]
  goal:
    train: [goal, goal disc, target disc, marker]
    held_out: [goal marker, target spot]
  platform:
    train: [platform, pedestal, stand]
    held_out: [podium, raised platform]
  carton:
    train: [cuboid, brick, rectangular block]
    held_out: [cuboid block, bar]
  cabinet:
    train: [drawer, cabinet, dresser]
    held_out: [chest of drawers, cupboard]
confusable:
  - [box, paper]
  - [ball, cube, cylinder]
  - [cup, bowl, cylinder]
  - [goal, ball, paper]
  - [carton, box, cube]
  - [platform, box, paper]
  - [cabinet, box]
# `pieces`: categories whose objects show as separate pieces in the image (a wall either side of its
# opening); instance selection answers a prompt of one with every piece of the object, not the largest.
pieces: [wall]
colours:
  red: [200, 40, 40]
  green: [40, 160, 60]
  blue: [40, 70, 200]
  yellow: [225, 200, 40]
  orange: [235, 130, 30]
  purple: [130, 50, 160]
  white: [235, 235, 230]
  black: [35, 35, 40]
  brown: [158, 115, 72]
  grey: [140, 140, 148]
  cream: [242, 235, 204]
  light blue: [165, 215, 230]
