# Instruction parser test set, dev part (two thirds).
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
  - {task: ball_in_box, text: "Could you put the red ball in the green box?", prompts: [red ball, green box]}
  - {task: ball_in_box, text: "can you move the orange ball into the grey tray", prompts: [orange ball, grey tray]}
  - {task: ball_in_box, text: "please shift the baseball into the crate", prompts: [baseball, crate]}
  - {task: ball_in_box, text: "relocate the blue ball to the container", prompts: [blue ball, container]}
  - {task: ball_in_box, text: "grab and put the red ball in the bin", prompts: [red ball, bin]}
  - {task: ball_in_box, text: "put the red one in the box", prompts: [red ball, box]}
  - {task: ball_in_box, text: "Would you kindly carry the sphere over to the green box", prompts: [sphere, green box]}
  - {task: ball_in_box, text: "lift the orange ball and lower it into the box", prompts: [orange ball, box]}
  - {task: ball_in_box, text: "I'd like the red ball in the green box, please", prompts: [red ball, green box]}
  - {task: ball_in_box, text: "take the blue ball and place it inside the grey tray", prompts: [blue ball, grey tray]}
  - {task: ball_in_box, text: "put the cup in the box", refuse: true}
  - {task: ball_in_box, text: "put the red mug into the green box", refuse: true}
  - {task: ball_in_box, text: "put the box in the ball", refuse: true}
  - {task: ball_in_box, text: "asdf qwerty", refuse: true}
  # cup_on_paper: [cup (pick), paper (place)]
  - {task: cup_on_paper, text: "Can you place the red mug on the sheet?", prompts: [red mug, sheet]}
  - {task: cup_on_paper, text: "set the mug down on the target", prompts: [mug, paper]}
  - {task: cup_on_paper, text: "could you carry the blue mug to the playing card", prompts: [blue mug, playing card]}
  - {task: cup_on_paper, text: "Transfer the glass cup onto the red paper please", prompts: [glass cup, red paper]}
  - {task: cup_on_paper, text: "relocate the tea cup to the white paper", prompts: [tea cup, white paper]}
  - {task: cup_on_paper, text: "place the cup on the marker", prompts: [cup, paper]}
  - {task: cup_on_paper, text: "put the blue one on the paper", prompts: [blue cup, paper]}
  - {task: cup_on_paper, text: "put the ball on the paper", refuse: true}
  - {task: cup_on_paper, text: "put the red cube on the playing card", refuse: true}
  # pick_to_bowl: [object (pick: cube, ball or cylinder), bowl (place)]
  - {task: pick_to_bowl, text: "can you put the can in the bowl", prompts: [can, bowl]}
  - {task: pick_to_bowl, text: "place the yellow ball in the container", prompts: [yellow ball, bowl]}
  - {task: pick_to_bowl, text: "transfer the purple can to the white bowl", prompts: [purple can, white bowl]}
  - {task: pick_to_bowl, text: "please move the tennis ball into the bowl", prompts: [tennis ball, bowl]}
  - {task: pick_to_bowl, text: "deliver the orange can to the target", prompts: [orange can, bowl]}
  - {task: pick_to_bowl, text: "shift the red ball to the bowl", prompts: [red ball, bowl]}
  - {task: pick_to_bowl, text: "toss the tin can into the salad bowl", prompts: [tin can, salad bowl]}
  - {task: pick_to_bowl, text: "carry the small cube over to the bowl", prompts: [small cube, bowl]}
  - {task: pick_to_bowl, text: "put the red one in the bowl", refuse: true}
  - {task: pick_to_bowl, text: "put the mug in the bowl", refuse: true}
  - {task: pick_to_bowl, text: "put the red cube and the yellow ball in the bowl", refuse: true}
  - {task: pick_to_bowl, text: "put the red cube in the box", refuse: true}
  # stack_cube: [cube_a (pick, red cube), cube_b (place, green cube)]
  - {task: stack_cube, text: "stack the red cube on the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "put the cube on the other cube", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "can you stack the red cube on top of the green one", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "move the blue cube onto the yellow cube", prompts: [blue cube, yellow cube]}
  - {task: stack_cube, text: "grab the red cube and put it on top of the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "put the red ball on the green cube", refuse: true}
  - {task: stack_cube, text: "stack the cup on the cube", refuse: true}
  # stack_cube_3d: the same slots as stack_cube
  - {task: stack_cube_3d, text: "please put the red block on the green one", prompts: [red block, green block]}
  - {task: stack_cube_3d, text: "place the cube on top of the other cube", prompts: [red cube, green cube]}
  - {task: stack_cube_3d, text: "pick up the red cube and drop it on the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube_3d, text: "set the red cube down on the green", prompts: [red cube, green cube]}
  - {task: stack_cube_3d, text: "hello there", refuse: true}
  # pick_cube: [cube (pick), goal (place: the green sphere marker)]
  - {task: pick_cube, text: "move the cube to the goal", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "carry the block to the green marker", prompts: [block, green sphere]}
  - {task: pick_cube, text: "Could you take the cube to the goal position?", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "lift the red cube up to the green sphere", prompts: [red cube, green sphere]}
  - {task: pick_cube, text: "grab the cube and bring it to the target location", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "relocate the cube to the destination", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "move the ball to the goal", refuse: true}
  - {task: pick_cube, text: "put it there", refuse: true}
  # pick_cube_3d: the same slots as pick_cube
  - {task: pick_cube_3d, text: "move the cube to the goal", prompts: [cube, green sphere]}
  - {task: pick_cube_3d, text: "take the block to the target", prompts: [block, green sphere]}
  - {task: pick_cube_3d, text: "can you lift the cube to the marker", prompts: [cube, green sphere]}
  - {task: pick_cube_3d, text: "shift the cube over to the green ball", prompts: [cube, green ball]}
  - {task: pick_cube_3d, text: "move the can to the goal", refuse: true}
  # place_sphere: [sphere (pick, blue sphere), bin (place)]
  - {task: place_sphere, text: "put the blue sphere in the bin", prompts: [blue sphere, bin]}
  - {task: place_sphere, text: "Could you drop the ball into the bin?", prompts: [ball, bin]}
  - {task: place_sphere, text: "move the blue ball to the shallow bin", prompts: [blue ball, shallow bin]}
  - {task: place_sphere, text: "transfer the sphere to the target", prompts: [sphere, bin]}
  - {task: place_sphere, text: "grab the ball and set it in the bin", prompts: [ball, bin]}
  - {task: place_sphere, text: "deliver the sphere into the bin please", prompts: [sphere, bin]}
  - {task: place_sphere, text: "put the mug in the bin", refuse: true}
  - {task: place_sphere, text: "put the bin in the sphere", refuse: true}
  # box_in_drawer: [drawer (place), box (pick)]
  - {task: box_in_drawer, text: "put the box in the drawer", prompts: [drawer, box]}
  - {task: box_in_drawer, text: "stow the red carton in the drawer", prompts: [drawer, red carton]}
  - {task: box_in_drawer, text: "Could you move the package into the drawer?", prompts: [drawer, package]}
  - {task: box_in_drawer, text: "transfer the box to the cabinet", prompts: [cabinet, box]}
  - {task: box_in_drawer, text: "place the box into the container", prompts: [drawer, box]}
  - {task: box_in_drawer, text: "pull the drawer open, then put the box in it", prompts: [drawer, box]}
  - {task: box_in_drawer, text: "put the ball in the drawer", refuse: true}
  - {task: box_in_drawer, text: "put the drawer in the box", refuse: true}
  # cube_stacking: [base_cube (place, red cube), middle_cube (pick, green cube), top_cube (pick, blue cube)]
  - {task: cube_stacking, text: "stack the green cube on the red cube, then the blue cube on the green cube", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "stack the green cube on the red one, then the blue one on the green", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "place the green cube onto the red cube, and then place the blue cube onto the green cube", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "stack the cubes", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "put the green cube on the red cube", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "put the blue cube on the green cube", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "can you place the green block on top of the red block, then the blue block on top of it", prompts: [red block, green block, blue block]}
  - {task: cube_stacking, text: "lift the green cube onto the red cube; next, lift the blue cube onto the green cube", prompts: [red cube, green cube, blue cube]}
  - {task: cube_stacking, text: "put the red cube on the blue cube", refuse: true}
  - {task: cube_stacking, text: "put the cube on the red cube", refuse: true}
  - {task: cube_stacking, text: "stack the green cube on the red cube, then the yellow cube on the green cube", refuse: true}
  # cup_stacking: [small_cup (pick, red cup), large_cup (place, blue cup)]
  - {task: cup_stacking, text: "put the red cup in the blue cup", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "stack the red cup into the blue one", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "nest the small red cup in the large blue cup", prompts: [small red cup, large blue cup]}
  - {task: cup_stacking, text: "Could you put the smaller cup into the bigger one?", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "transfer the red cup to the blue cup please", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "put the red cup in the target", prompts: [red cup, blue cup]}
  - {task: cup_stacking, text: "put the blue cup in the red cup", refuse: true}
  - {task: cup_stacking, text: "put the red cup on the paper", refuse: true}
  # incline_pick_place: [cuboid (pick, category carton), platform (place)]
  - {task: incline_pick_place, text: "put the cuboid on the platform", prompts: [cuboid, platform]}
  - {task: incline_pick_place, text: "could you carry the cuboid onto the high platform", prompts: [cuboid, high platform]}
  - {task: incline_pick_place, text: "lift the block onto the platform", prompts: [block, platform]}
  - {task: incline_pick_place, text: "Can you set the yellow cuboid on the grey platform?", prompts: [yellow cuboid, grey platform]}
  - {task: incline_pick_place, text: "transfer the cuboid up to the platform please", prompts: [cuboid, platform]}
  - {task: incline_pick_place, text: "deliver the cuboid to the goal", prompts: [cuboid, platform]}
  - {task: incline_pick_place, text: "put the cup on the platform", refuse: true}
  - {task: incline_pick_place, text: "put the cuboid in the bowl", refuse: true}
  # wall_avoidance: [wall_1 (grey wall), wall_2 (brown wall), goal]: every slot a place
  - {task: wall_avoidance, text: "go to the goal", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "reach the goal between the walls", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "Could you move to the red goal?", prompts: [grey wall, brown wall, red goal]}
  - {task: wall_avoidance, text: "touch the orange goal", prompts: [grey wall, brown wall, orange goal]}
  - {task: wall_avoidance, text: "go through the grey wall and the brown wall and reach the goal", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "can you reach the goal please", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "head to the goal marker", prompts: [grey wall, brown wall, goal marker], note: "a phrasing of the goal category (prompts/vocabulary.yaml)"}
  - {task: wall_avoidance, text: "go to the goal past both walls", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "move the gripper to the goal", prompts: [grey wall, brown wall, goal]}
  - {task: wall_avoidance, text: "go to the blue wall", refuse: true}
  - {task: wall_avoidance, text: "reach the cube", refuse: true}
