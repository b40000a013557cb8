# The paper's simulation task Incline Pick-and-Place (medium): carry a cuboid onto a platform
# whose height varies (an instance parameter: 2 and 10 cm in train); both locations vary.
name: incline_pick_place
env_id: LangcompoInclinePickPlace-v1
description: Pick the cuboid and place it on top of the platform.
demonstrator: scripted
instances: instances_paper.yaml
slots:
  - {name: cuboid, categories: [carton], prompt: cuboid, role: pick, x: [-0.10, 0.04], y: [-0.16, -0.06]}
  - {name: platform, categories: [platform], prompt: platform, role: place, x: [-0.08, 0.04], y: [0.07, 0.14]}
phases: {approach: 20, descend: 12, grasp: 8, lift: 15, transport: 22, lower: 12, release: 8, retreat: 8}
settle_steps: 20
camera: {width: 128, height: 128}
