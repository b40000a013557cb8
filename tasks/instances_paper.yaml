# Object instances of the paper's four simulation tasks (wall_avoidance, incline_pick_place,
# cup_stacking, cube_stacking), kept apart from instances.yaml, whose hash the other tasks'
# datasets record. Sizes in metres, colours RGB in [0, 1]. Slots that share a category are told
# apart by colour name (the spec's `colors:`), so an unseen instance keeps its slot's colour name
# in another shade. Geometric task parameters that are not positions (platform height, cup sizes)
# are instance parameters: the train split holds both ends of each range, so corners-first
# training layouts cover them, and the unseen split lies inside.
#   wall:     half_length (the wall's half extent along x), thickness (along y), height,
#             opening (the gap's width along x); the slot's x is the gap's centre
#   goal:     radius (a flat disc on the table; the TCP is to reach REACH_Z above its centre)
#   platform: half_x, half_y, height (a fixed block whose top the cuboid is placed on)
#   carton:   half_x, half_y, half_z (the cuboid) | cup: radius, height, wall, handle | cube: half_size
instances:
  # --- wall_avoidance
  - {id: grey_wall, category: wall, split: train, color: [0.55, 0.55, 0.58], color_name: grey, half_length: 0.22, thickness: 0.02, height: 0.05, opening: 0.08}
  - {id: brown_wall, category: wall, split: train, color: [0.60, 0.42, 0.25], color_name: brown, half_length: 0.22, thickness: 0.02, height: 0.05, opening: 0.08}
  - {id: dark_grey_wall, category: wall, split: unseen, color: [0.38, 0.38, 0.42], color_name: grey, half_length: 0.22, thickness: 0.02, height: 0.05, opening: 0.08}
  - {id: dark_brown_wall, category: wall, split: unseen, color: [0.45, 0.30, 0.16], color_name: brown, half_length: 0.22, thickness: 0.02, height: 0.05, opening: 0.08}
  - {id: red_goal, category: goal, split: train, color: [0.85, 0.15, 0.12], color_name: red, radius: 0.025}
  - {id: orange_goal, category: goal, split: unseen, color: [0.95, 0.50, 0.10], color_name: orange, radius: 0.022}
  - {id: magenta_goal, category: goal, split: unseen, color: [0.80, 0.20, 0.65], color_name: magenta, radius: 0.028}
  # --- incline_pick_place: platforms at both ends of the height range (train) and inside it (unseen)
  - {id: low_platform, category: platform, split: train, color: [0.25, 0.40, 0.80], color_name: blue, half_x: 0.05, half_y: 0.05, height: 0.02}
  - {id: high_platform, category: platform, split: train, color: [0.25, 0.40, 0.80], color_name: blue, half_x: 0.05, half_y: 0.05, height: 0.10}
  - {id: green_platform, category: platform, split: unseen, color: [0.25, 0.65, 0.35], color_name: green, half_x: 0.048, half_y: 0.052, height: 0.045}
  - {id: grey_platform, category: platform, split: unseen, color: [0.55, 0.55, 0.58], color_name: grey, half_x: 0.052, half_y: 0.048, height: 0.075}
  - {id: brown_cuboid, category: carton, split: train, color: [0.66, 0.48, 0.30], color_name: brown, half_x: 0.030, half_y: 0.020, half_z: 0.025}
  - {id: red_cuboid, category: carton, split: unseen, color: [0.80, 0.20, 0.18], color_name: red, half_x: 0.026, half_y: 0.018, half_z: 0.028}
  - {id: yellow_cuboid, category: carton, split: unseen, color: [0.95, 0.85, 0.25], color_name: yellow, half_x: 0.034, half_y: 0.022, half_z: 0.022}
  # --- cup_stacking: small (red) cups go into large (blue) ones; sizes at both ends in train
  - {id: small_red_cup, category: cup, split: train, color: [0.85, 0.15, 0.12], color_name: red, radius: 0.020, height: 0.065, wall: 0.004, handle: false}
  - {id: wide_red_cup, category: cup, split: train, color: [0.85, 0.15, 0.12], color_name: red, radius: 0.026, height: 0.075, wall: 0.004, handle: false}
  - {id: dark_red_cup, category: cup, split: unseen, color: [0.60, 0.08, 0.08], color_name: red, radius: 0.022, height: 0.070, wall: 0.004, handle: false}
  - {id: pink_red_cup, category: cup, split: unseen, color: [0.95, 0.40, 0.40], color_name: red, radius: 0.024, height: 0.068, wall: 0.004, handle: false}
  - {id: narrow_blue_cup, category: cup, split: train, color: [0.25, 0.40, 0.80], color_name: blue, radius: 0.038, height: 0.055, wall: 0.004, handle: false}
  - {id: large_blue_cup, category: cup, split: train, color: [0.25, 0.40, 0.80], color_name: blue, radius: 0.045, height: 0.065, wall: 0.004, handle: false}
  - {id: navy_cup, category: cup, split: unseen, color: [0.10, 0.18, 0.50], color_name: blue, radius: 0.041, height: 0.060, wall: 0.004, handle: false}
  - {id: sky_blue_cup, category: cup, split: unseen, color: [0.45, 0.65, 0.95], color_name: blue, radius: 0.043, height: 0.058, wall: 0.004, handle: false}
  # --- cube_stacking: one cube per colour in train, other sizes and shades unseen
  - {id: red_cube, category: cube, split: train, color: [0.85, 0.15, 0.12], color_name: red, half_size: 0.020}
  - {id: green_cube, category: cube, split: train, color: [0.20, 0.70, 0.30], color_name: green, half_size: 0.020}
  - {id: blue_cube, category: cube, split: train, color: [0.15, 0.35, 0.85], color_name: blue, half_size: 0.020}
  - {id: dark_red_cube, category: cube, split: unseen, color: [0.60, 0.08, 0.08], color_name: red, half_size: 0.022}
  - {id: lime_cube, category: cube, split: unseen, color: [0.55, 0.85, 0.25], color_name: green, half_size: 0.018}
  - {id: navy_cube, category: cube, split: unseen, color: [0.10, 0.18, 0.55], color_name: blue, half_size: 0.019}
  - {id: orange_red_cube, category: cube, split: unseen, color: [0.90, 0.30, 0.15], color_name: red, half_size: 0.018}
  - {id: dark_green_cube, category: cube, split: unseen, color: [0.10, 0.45, 0.20], color_name: green, half_size: 0.022}
  - {id: sky_blue_cube, category: cube, split: unseen, color: [0.45, 0.65, 0.95], color_name: blue, half_size: 0.021}
