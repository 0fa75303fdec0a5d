# The YCB 025_mug (textured.obj of DATA/real/mesh_ycb_025_mug, copied here as ycb_025_mug.obj): centimetres, z up.
# Annotated by hand from the mesh's vertices: the body's axis at its bottom and rim, and the handle tube's centre on
# its outer branch at the handle's middle height.
frame: object
scale: 0.01
up: z
keypoints:
  bottom_center: [-0.37, 0.06, -3.90]
  top_center: [-0.37, 0.06, 4.22]
  handle_center: [6.23, -0.27, 0.30]
