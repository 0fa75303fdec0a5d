%YAML:1.0
frame: world
keypoints:
  - { name: bottom_center, world: [ 0.0, -0.02, 0.0 ] }
  - { name: top_center, world: [ 0.01, -0.02, 0.05 ] }
  - { name: handle_center, world: [ 0.02, -0.02, 0.1 ] }
