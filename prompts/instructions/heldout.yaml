# Instruction parser test set, held-out part (one third): score it only at the end.
#
# Plain-English instructions over every task in tasks/ and what
# langcompo.segment.instruction.instruction_prompts must give: one prompt per slot, in the task's
# slot order (box_in_drawer: drawer, box; cube_stacking: red base, green middle, blue top;
# wall_avoidance: grey wall, brown wall, goal), or `refuse: true` for a sentence that must be refused
# with a one-line InstructionError. Written before the parser was run on them; dev.yaml (two thirds)
# may be looked at while changing rules, heldout.yaml (one third) is scored only at the end.
#
# What "mapped right" means (the prompts feed the segmenter and the oracle judge, which resolve a
# vocabulary phrasing with an optional leading colour, an instance name or a slot's own prompt):
# - a noun phrase that names the object keeps its words as typed, lower-cased and without
#   determiners: colour and kind words stay ("red mug", "tennis ball", "piece of paper");
# - a role noun that says where but not what ("the target", "the goal", "the marker", "the
#   destination", "the container" where the slot's category has no such noun), a slot's own name
#   ("the small cup", "the goal" of pick_cube), a plural naming several slots ("the walls", "the
#   cubes") and an unnamed place slot give the slot's default prompt; a colour word with a role
#   noun takes the place of the default prompt's colour ("the red goal", "the green marker");
# - "one" (or a bare colour, "the green") takes the head noun of the sentence's phrase for the same
#   kind of object, else the slot's default prompt's ("the red one" in ball_in_box: "red ball");
# - where several slots share a category, a phrase without a colour takes its slot's default colour
#   ("the cube on the other cube" in stack_cube: "red cube", "green cube"), since a bare "cube"
#   cannot pick one of them;
# - a multi-step task may be named in full or in part: slots it leaves out get their defaults;
# - refused: an object of a category no slot takes, the task's target named as what moves (or the
#   reverse), a colour none of a colour-told slot's objects has, two objects for one slot, a phrase
#   that could be several objects ("the object" in pick_to_bowl), nothing named, nonsense.
sentences:
  # ball_in_box: [ball (pick), box (place)]
  - {task: ball_in_box, text: "Transfer the tennis ball to the blue box.", prompts: [tennis ball, blue box]}
  - {task: ball_in_box, text: "Deliver the white ball to the box", prompts: [white ball, box]}
  - {task: ball_in_box, text: "drop the ball into the target", prompts: [ball, box]}
  - {task: ball_in_box, text: "stow the rubber ball in the tray", prompts: [rubber ball, tray]}
  - {task: ball_in_box, text: "bring the tennis ball to the storage box", prompts: [tennis ball, storage box]}
  - {task: ball_in_box, text: "put the red ball and the blue ball in the box", refuse: true}
  # cup_on_paper: [cup (pick), paper (place)]
  - {task: cup_on_paper, text: "put the glass on the paper", prompts: [glass, paper]}
  - {task: cup_on_paper, text: "move the white cup onto the yellow paper", prompts: [white cup, yellow paper]}
  - {task: cup_on_paper, text: "grab the coffee cup and put it on the card", prompts: [coffee cup, card]}
  - {task: cup_on_paper, text: "stand the red mug on the piece of paper", prompts: [red mug, piece of paper]}
  - {task: cup_on_paper, text: "put the paper on the cup", refuse: true}
  # pick_to_bowl: [object (pick: cube, ball or cylinder), bowl (place)]
  - {task: pick_to_bowl, text: "Could you drop the red cube into the green bowl?", prompts: [red cube, green bowl]}
  - {task: pick_to_bowl, text: "Grab the blue block and drop it in the dish", prompts: [blue block, dish]}
  - {task: pick_to_bowl, text: "lift the green cylinder and put it into the blue bowl", prompts: [green cylinder, blue bowl]}
  - {task: pick_to_bowl, text: "I need you to bring the green can to the bowl", prompts: [green can, bowl]}
  - {task: pick_to_bowl, text: "put the object in the bowl", refuse: true}
  - {task: pick_to_bowl, text: "put it in the bowl", refuse: true}
  # stack_cube: [cube_a (pick, red cube), cube_b (place, green cube)]
  - {task: stack_cube, text: "Could you place the red block onto the green block?", prompts: [red block, green block]}
  - {task: stack_cube, text: "lift the red cube and set it on the green", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "transfer the red block to the top of the green block", prompts: [red block, green block]}
  # stack_cube_3d: the same slots as stack_cube
  - {task: stack_cube_3d, text: "stack the red cube on the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube_3d, text: "Would you move the red cube onto the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube_3d, text: "stack the bowl on the cube", refuse: true}
  # pick_cube: [cube (pick), goal (place: the green sphere marker)]
  - {task: pick_cube, text: "bring the red cube to the target", prompts: [red cube, green sphere]}
  - {task: pick_cube, text: "pick up the cube and move it to the green goal", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "can you deliver the red block to the goal marker", prompts: [red block, green sphere]}
  - {task: pick_cube, text: "move the cup to the goal", refuse: true}
  # pick_cube_3d: the same slots as pick_cube
  - {task: pick_cube_3d, text: "please bring the red cube to the green sphere", prompts: [red cube, green sphere]}
  - {task: pick_cube_3d, text: "pick up the red cube and carry it to the goal", prompts: [red cube, green sphere]}
  - {task: pick_cube_3d, text: "!!!", refuse: true}
  # place_sphere: [sphere (pick, blue sphere), bin (place)]
  - {task: place_sphere, text: "place the sphere in the container", prompts: [sphere, bin]}
  - {task: place_sphere, text: "can you carry the blue sphere over to the bin", prompts: [blue sphere, bin]}
  - {task: place_sphere, text: "pick up the blue one and drop it in the bin", prompts: [blue sphere, bin]}
  - {task: place_sphere, text: "put the cube in the bin", refuse: true}
  # box_in_drawer: [drawer (place), box (pick)]
  - {task: box_in_drawer, text: "open the drawer and put the white carton inside", prompts: [drawer, white carton]}
  - {task: box_in_drawer, text: "carry the carton over to the drawer", prompts: [drawer, carton]}
  - {task: box_in_drawer, text: "can you grab the parcel and drop it in the drawer", prompts: [drawer, parcel]}
  - {task: box_in_drawer, text: "put the box in the bowl", refuse: true}
  # cube_stacking: [base_cube (place, red cube), middle_cube (pick, green cube), top_cube (pick, blue cube)]
  - {task: cube_stacking, text: "put the green block on the red block and the blue block on the green block", prompts: [red block, green block, blue block]}
  - {task: cube_stacking, text: "Could you stack the three cubes into a tower?", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "first move the green cube onto the red one and then the blue one onto the green one", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "put the yellow cube on the red cube", refuse: true}
  - {task: cube_stacking, text: "stack the cups", refuse: true}
  # cup_stacking: [small_cup (pick, red cup), large_cup (place, blue cup)]
  - {task: cup_stacking, text: "place the small cup inside the large cup", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "drop the cup into the blue cup", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "can you lift the red cup and lower it into the blue cup", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "put the green cup in the blue cup", refuse: true}
  # incline_pick_place: [cuboid (pick, category carton), platform (place)]
  - {task: incline_pick_place, text: "place the red cuboid on top of the green platform", prompts: [red cuboid, green platform]}
  - {task: incline_pick_place, text: "move the brown box to the target", prompts: [brown box, platform]}
  - {task: incline_pick_place, text: "pick up the brown cuboid and put it on the low platform", prompts: [brown cuboid, low platform]}
  - {task: incline_pick_place, text: "put the platform on the cuboid", refuse: true}
  # wall_avoidance: [wall_1 (grey wall), wall_2 (brown wall), goal]: every slot a place
  - {task: wall_avoidance, text: "reach the goal", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "navigate through the walls to the target", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "reach the magenta goal without touching the walls", prompts: [grey wall, brown wall, magenta goal]}
  - {task: wall_avoidance, text: "reach the target avoiding the grey wall", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "put the ball in the goal", refuse: true}
