# Plain-English instructions and the prompts they must give, one per slot in the task's slot order
# (langcompo.segment.instruction.instruction_prompts). Written for the tests, not taken from the
# parser's output: `refuse: true` entries must be refused with a one-line InstructionError.
sentences:
  # ball_in_box: slots ball (pick), box (place)
  - {task: ball_in_box, text: "put the red ball in the green box", prompts: [red ball, green box]}
  - {task: ball_in_box, text: "Place the blue ball into the grey tray.", prompts: [blue ball, grey tray]}
  - {task: ball_in_box, text: "drop the tennis ball in the box", prompts: [tennis ball, box]}
  - {task: ball_in_box, text: "Move the orange ball to the blue box", prompts: [orange ball, blue box]}
  - {task: ball_in_box, text: "set the ball inside the box", prompts: [ball, box]}
  - {task: ball_in_box, text: "toss the white ball into the green crate!", prompts: [white ball, green crate]}
  - {task: ball_in_box, text: "Pick up the red ball and put it in the green box", prompts: [red ball, green box]}
  - {task: ball_in_box, text: "pick up the yellow ball, then drop it into the brown carton", prompts: [yellow ball, brown carton]}
  - {task: ball_in_box, text: "the red ball goes into the blue box", prompts: [red ball, blue box]}
  - {task: ball_in_box, text: "Into the green box, put the blue ball.", prompts: [blue ball, green box]}
  - {task: ball_in_box, text: "in the box, place the ball please", prompts: [ball, box]}
  - {task: ball_in_box, text: "Could you please put the baseball in the grey tray?", prompts: [baseball, grey tray]}
  - {task: ball_in_box, text: "please move the sphere into the container, thanks", prompts: [sphere, container]}
  - {task: ball_in_box, text: "I'd like you to put the orange ball in the box", prompts: [orange ball, box]}
  - {task: ball_in_box, text: "grab the red ball and toss it in the blue bin", prompts: [red ball, blue bin]}
  - {task: ball_in_box, text: "red ball, green box", prompts: [red ball, green box]}
  - {task: ball_in_box, text: "put the rubber ball in the storage box", prompts: [rubber ball, storage box]}
  - {task: ball_in_box, text: "Can you drop the blue ball onto the tray for me", prompts: [blue ball, tray]}
  - {task: ball_in_box, text: "pick the ball up and place it in the box", prompts: [ball, box]}
  - {task: ball_in_box, text: "the orange ball should go in the grey box", prompts: [orange ball, grey box]}
  - {task: ball_in_box, text: "put the red orb in the box", prompts: [red orb, box], note: "'orb' is in no word list: the sentence encoder"}
  - {task: ball_in_box, text: "drop the little globe into the crate", prompts: [little globe, crate], note: "the sentence encoder"}
  - {task: ball_in_box, text: "pick up the ball", prompts: [ball, box]}
  # cup_on_paper: slots cup (pick), paper (place)
  - {task: cup_on_paper, text: "put the red mug on the playing card", prompts: [red mug, playing card]}
  - {task: cup_on_paper, text: "Place the white cup onto the sheet of paper.", prompts: [white cup, sheet of paper]}
  - {task: cup_on_paper, text: "set the glass cup on top of the yellow paper", prompts: [glass cup, yellow paper]}
  - {task: cup_on_paper, text: "move the blue mug to the red paper", prompts: [blue mug, red paper]}
  - {task: cup_on_paper, text: "could you put the coffee cup on the card", prompts: [coffee cup, card]}
  - {task: cup_on_paper, text: "pick up the mug and set it down on the paper", prompts: [mug, paper]}
  - {task: cup_on_paper, text: "the red mug goes on the playing card", prompts: [red mug, playing card]}
  - {task: cup_on_paper, text: "On the yellow paper, place the light blue cup", prompts: [light blue cup, yellow paper]}
  - {task: cup_on_paper, text: "please put the tea cup onto the piece of paper", prompts: [tea cup, piece of paper]}
  - {task: cup_on_paper, text: "Kindly place the glass on the cream card", prompts: [glass, cream card]}
  - {task: cup_on_paper, text: "grab the white cup and put it on top of the white paper", prompts: [white cup, white paper]}
  - {task: cup_on_paper, text: "blue mug, red paper", prompts: [blue mug, red paper]}
  - {task: cup_on_paper, text: "put the cup on the paper sheet now", prompts: [cup, paper sheet]}
  # pick_to_bowl: slots object (pick: cube, ball or cylinder), bowl (place); the sentence names the object
  - {task: pick_to_bowl, text: "put the red cube in the bowl", prompts: [red cube, bowl]}
  - {task: pick_to_bowl, text: "Drop the purple can into the green bowl", prompts: [purple can, green bowl]}
  - {task: pick_to_bowl, text: "move the blue cube to the white bowl", prompts: [blue cube, white bowl]}
  - {task: pick_to_bowl, text: "place the orange can inside the bowl", prompts: [orange can, bowl]}
  - {task: pick_to_bowl, text: "pick up the yellow ball and drop it in the bowl", prompts: [yellow ball, bowl]}
  - {task: pick_to_bowl, text: "the green cylinder goes into the blue bowl", prompts: [green cylinder, blue bowl]}
  - {task: pick_to_bowl, text: "Into the bowl, toss the red ball", prompts: [red ball, bowl]}
  - {task: pick_to_bowl, text: "please put the yellow block in the dish", prompts: [yellow block, dish]}
  - {task: pick_to_bowl, text: "pick up the purple can", prompts: [purple can, bowl]}
  - {task: pick_to_bowl, text: "could you set the green cube in the soup bowl", prompts: [green cube, soup bowl]}
  - {task: pick_to_bowl, text: "put the soda can in the bowl, thank you", prompts: [soda can, bowl]}
  - {task: pick_to_bowl, text: "orange can, green bowl", prompts: [orange can, green bowl]}
  # stack_cube: cube_a (pick), cube_b (place): by role, both are cubes
  - {task: stack_cube, text: "put the red cube on the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "stack the red cube on top of the green one", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "place the blue block onto the yellow block", prompts: [blue block, yellow block]}
  - {task: stack_cube, text: "Pick up the green cube and set it on the red cube", prompts: [green cube, red cube]}
  - {task: stack_cube, text: "the red cube goes on top of the green cube", prompts: [red cube, green cube]}
  - {task: stack_cube, text: "On the green cube, put the red cube.", prompts: [red cube, green cube]}
  # pick_cube: cube (pick), goal (place, the green sphere marker)
  - {task: pick_cube, text: "move the cube to the goal", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "pick up the red cube and bring it to the green sphere", prompts: [red cube, green sphere]}
  - {task: pick_cube, text: "pick up the cube", prompts: [cube, green sphere]}
  - {task: pick_cube, text: "please put the block on the green ball", prompts: [block, green ball]}
  # box_in_drawer: drawer (place) comes first in slot order, box (pick)
  - {task: box_in_drawer, text: "put the box in the drawer", prompts: [drawer, box]}
  - {task: box_in_drawer, text: "Place the brown carton inside the drawer.", prompts: [drawer, brown carton]}
  - {task: box_in_drawer, text: "open the drawer and put the box in it", prompts: [drawer, box], note: "'it' after a place preposition refers to the drawer"}
  - {task: box_in_drawer, text: "the package goes into the cabinet", prompts: [cabinet, package]}
  - {task: box_in_drawer, text: "into the drawer, move the box", prompts: [drawer, box]}
  # written after the parser, before running it on them
  - {task: ball_in_box, text: "Hey robot, stick the blue ball in the green box.", prompts: [blue ball, green box]}
  - {task: ball_in_box, text: "would you mind placing the red ball into the box", prompts: [red ball, box]}
  - {task: cup_on_paper, text: "lay the white cup on the sheet", prompts: [white cup, sheet]}
  - {task: cup_on_paper, text: "the blue mug belongs on the red paper", prompts: [blue mug, red paper]}
  - {task: pick_to_bowl, text: "take the purple can and drop it into the white bowl", prompts: [purple can, white bowl]}
  - {task: pick_to_bowl, text: "I want you to move the green can over to the bowl", prompts: [green can, bowl]}
  - {task: stack_cube, text: "set the red block on the green block please", prompts: [red block, green block]}
  - {task: box_in_drawer, text: "please place the carton into the drawer", prompts: [drawer, carton]}
  # refusals
  - {task: ball_in_box, text: "hello there", refuse: true}
  - {task: ball_in_box, text: "put it in there", refuse: true}
  - {task: ball_in_box, text: "put the box in the ball", refuse: true}
  - {task: ball_in_box, text: "put the banana in the box", refuse: true}
  - {task: ball_in_box, text: "put the red ball and the blue ball in the box", refuse: true}
  - {task: cup_on_paper, text: "put the cup on the bowl", refuse: true}
  - {task: pick_to_bowl, text: "put it in the bowl", refuse: true}
  - {task: pick_to_bowl, text: "put the bowl in the cube", refuse: true}
  - {task: stack_cube, text: "red cube, green cube", refuse: true}
  - {task: box_in_drawer, text: "put the drawer in the box", refuse: true}
