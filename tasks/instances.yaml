# Object instances, per category a `train` split (the objects demonstrations are recorded with)
# and a disjoint `unseen` split for category-level evaluation. Sizes in metres, colours RGB in
# [0, 1] with the name a prompt would use. Swap in your own file with `--instances FILE`.
# Shape parameters per category:
#   ball: radius | box: half_x, half_y, height, wall | cup: radius, height, wall, handle
#   paper: half_x, half_y | bowl: radius, height, wall | cube: half_size
#   cylinder: radius, half_height
# Any instance may give `mesh: FILE` (OBJ/GLB/STL, relative to this file) and `scale` instead;
# the shape parameters are then derived from the mesh bounds unless given.
instances:
  # --- ball
  - {id: tennis_ball, category: ball, split: train, color: [0.78, 0.86, 0.20], color_name: yellow, radius: 0.020}
  - {id: red_ball, category: ball, split: unseen, color: [0.85, 0.12, 0.10], color_name: red, radius: 0.017}
  - {id: blue_ball, category: ball, split: unseen, color: [0.15, 0.30, 0.85], color_name: blue, radius: 0.023}
  - {id: baseball, category: ball, split: unseen, color: [0.92, 0.92, 0.88], color_name: white, radius: 0.0185}
  - {id: orange_ball, category: ball, split: unseen, color: [0.95, 0.50, 0.10], color_name: orange, radius: 0.0245}
  # --- box (open container)
  - {id: carton_box, category: box, split: train, color: [0.62, 0.45, 0.28], color_name: brown, half_x: 0.060, half_y: 0.055, height: 0.045, wall: 0.006}
  - {id: blue_box, category: box, split: unseen, color: [0.20, 0.35, 0.80], color_name: blue, half_x: 0.070, half_y: 0.060, height: 0.040, wall: 0.006}
  - {id: green_box, category: box, split: unseen, color: [0.20, 0.60, 0.25], color_name: green, half_x: 0.055, half_y: 0.065, height: 0.055, wall: 0.006}
  - {id: grey_tray, category: box, split: unseen, color: [0.55, 0.55, 0.58], color_name: grey, half_x: 0.065, half_y: 0.065, height: 0.032, wall: 0.006}
  # --- cup (with a handle: mug)
  - {id: white_cup, category: cup, split: train, color: [0.90, 0.90, 0.92], color_name: white, radius: 0.025, height: 0.080, wall: 0.004, handle: false}
  - {id: red_mug, category: cup, split: unseen, color: [0.80, 0.15, 0.15], color_name: red, radius: 0.027, height: 0.075, wall: 0.004, handle: true}
  - {id: blue_mug, category: cup, split: unseen, color: [0.20, 0.30, 0.75], color_name: blue, radius: 0.024, height: 0.090, wall: 0.004, handle: true}
  - {id: glass_cup, category: cup, split: unseen, color: [0.65, 0.85, 0.90], color_name: light blue, radius: 0.022, height: 0.085, wall: 0.003, handle: false}
  # --- paper / card (flat target)
  - {id: white_paper, category: paper, split: train, color: [0.96, 0.96, 0.96], color_name: white, half_x: 0.050, half_y: 0.070}
  - {id: red_paper, category: paper, split: unseen, color: [0.85, 0.20, 0.20], color_name: red, half_x: 0.055, half_y: 0.065}
  - {id: playing_card, category: paper, split: unseen, color: [0.95, 0.92, 0.80], color_name: cream, half_x: 0.044, half_y: 0.060}
  - {id: yellow_paper, category: paper, split: unseen, color: [0.95, 0.85, 0.25], color_name: yellow, half_x: 0.060, half_y: 0.075}
  # --- bowl
  - {id: blue_bowl, category: bowl, split: train, color: [0.25, 0.40, 0.80], color_name: blue, radius: 0.045, height: 0.045, wall: 0.005}
  - {id: white_bowl, category: bowl, split: unseen, color: [0.92, 0.92, 0.92], color_name: white, radius: 0.042, height: 0.040, wall: 0.005}
  - {id: green_bowl, category: bowl, split: unseen, color: [0.25, 0.65, 0.35], color_name: green, radius: 0.048, height: 0.050, wall: 0.005}
  # --- cube
  - {id: red_cube, category: cube, split: train, color: [0.85, 0.15, 0.12], color_name: red, half_size: 0.020}
  - {id: blue_cube, category: cube, split: unseen, color: [0.15, 0.35, 0.85], color_name: blue, half_size: 0.018}
  - {id: green_cube, category: cube, split: unseen, color: [0.20, 0.70, 0.30], color_name: green, half_size: 0.022}
  - {id: yellow_cube, category: cube, split: unseen, color: [0.95, 0.85, 0.20], color_name: yellow, half_size: 0.019}
  # --- cylinder
  - {id: green_can, category: cylinder, split: train, color: [0.20, 0.65, 0.30], color_name: green, radius: 0.020, half_height: 0.030}
  - {id: purple_can, category: cylinder, split: unseen, color: [0.55, 0.25, 0.70], color_name: purple, radius: 0.018, half_height: 0.035}
  - {id: orange_can, category: cylinder, split: unseen, color: [0.95, 0.55, 0.15], color_name: orange, radius: 0.022, half_height: 0.026}
