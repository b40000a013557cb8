# The paper's simulation task Cube Stacking (hard): stack three cubes into a tower - the green
# cube onto the red one, then the blue cube onto the green one: two pick-and-place steps, so the
# temporal gating chooses among three objects.
name: cube_stacking
env_id: LangcompoCubeStacking-v1
description: Stack the green cube on the red cube, then the blue cube on the green cube.
demonstrator: scripted
instances: instances_paper.yaml
slots:
  - {name: base_cube, categories: [cube], colors: [red], prompt: red cube, role: place, x: [-0.08, 0.04], y: [0.07, 0.14]}
  - {name: middle_cube, categories: [cube], colors: [green], prompt: green cube, role: pick, x: [-0.10, 0.04], y: [-0.04, 0.03]}
  - {name: top_cube, categories: [cube], colors: [blue], prompt: blue cube, role: pick, x: [-0.10, 0.04], y: [-0.16, -0.09]}
phases: {approach_1: 18, descend_1: 10, grasp_1: 8, lift_1: 12, transport_1: 20, lower_1: 10, release_1: 6, retreat_1: 8,
         approach_2: 18, descend_2: 10, grasp_2: 8, lift_2: 12, transport_2: 20, lower_2: 10, release_2: 6, retreat_2: 8}
settle_steps: 20
camera: {width: 128, height: 128}
