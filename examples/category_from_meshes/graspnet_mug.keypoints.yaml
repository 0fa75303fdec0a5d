# The 6-DoF GraspNet mug (mug.obj of DATA/real/mesh_mug_6dofgraspnet, copied here as graspnet_mug.obj): normalised
# units (0.55 tall), y up; scale 0.17 makes it a 9.4 cm mug. Annotated by hand as the YCB mug.
frame: object
scale: 0.17
up: y
keypoints:
  bottom_center: [-0.097, -0.277, 0.0]
  top_center: [-0.097, 0.277, 0.0]
  handle_center: [0.31, -0.011, 0.0]
