# Object instances of the box_in_drawer task (kept apart from instances.yaml, whose hash the other
# tasks' datasets record). Sizes in metres, colours RGB in [0, 1].
#   cabinet: bay_width (drawer bay, inside), depth, height, max_opening (the prismatic joint's upper
#            limit); optional: plinth, wall, open_to (the opening the demonstrator pulls to),
#            handle_standoff, compartment_width, compartment_height, drawer_color, handle_color
#   carton:  half_x, half_y, half_z (a closed cuboid box)
instances:
  # --- cabinet with one drawer and an open compartment beside it (-y side)
  - {id: white_cabinet, category: cabinet, split: train, color: [0.86, 0.84, 0.78], color_name: white,
     bay_width: 0.17, depth: 0.21, height: 0.15, max_opening: 0.16, open_to: 0.15,
     drawer_color: [0.50, 0.62, 0.76], handle_color: [0.15, 0.15, 0.16]}
  - {id: oak_cabinet, category: cabinet, split: unseen, color: [0.66, 0.50, 0.32], color_name: brown,
     bay_width: 0.18, depth: 0.22, height: 0.16, max_opening: 0.17, open_to: 0.155,
     drawer_color: [0.78, 0.64, 0.44], handle_color: [0.70, 0.70, 0.72]}
  # --- carton box
  - {id: carton, category: carton, split: train, color: [0.66, 0.48, 0.30], color_name: brown, half_x: 0.030, half_y: 0.022, half_z: 0.025}
  - {id: white_carton, category: carton, split: unseen, color: [0.92, 0.92, 0.90], color_name: white, half_x: 0.026, half_y: 0.020, half_z: 0.028}
  - {id: red_carton, category: carton, split: unseen, color: [0.80, 0.20, 0.18], color_name: red, half_x: 0.034, half_y: 0.024, half_z: 0.022}
