#!/usr/bin/python3
"""Pictures of keyshape infer bundles: per bundle, the completed mesh (grey, shaded by its normals) with the observed
voxels (blue) and the keypoints (red), seen from the camera, from the side and from above (world = camera frame
here). Needs Debian's python3-open3d and numpy.
   /usr/bin/python3 tools/docs/infer_figure.py OUT.png BUNDLE [BUNDLE...]"""
import json, sys
import numpy as np
import open3d as o3d

SIZE, PAD = 300, 12


def panel(mesh, observed, keypoints, axes, flip):
    """An orthographic view: mesh points shaded by normals, observed points, keypoints."""
    img = np.full((SIZE, SIZE, 3), 255, np.uint8)
    pts = np.asarray(mesh.vertices)
    allp = np.vstack([pts, observed]) if len(observed) else pts
    lo, hi = allp[:, axes].min(0), allp[:, axes].max(0)
    scale = (SIZE - 2 * PAD) / max(hi - lo)
    def px(p):
        uv = (p[:, axes] - lo) * scale + PAD
        if flip[0]: uv[:, 0] = SIZE - 1 - uv[:, 0]
        if flip[1]: uv[:, 1] = SIZE - 1 - uv[:, 1]
        return np.clip(uv.astype(int), 0, SIZE - 1)
    depth_axis = 3 - sum(axes)
    sample = mesh.sample_points_uniformly(60000)
    sp, sn = np.asarray(sample.points), np.asarray(sample.normals)
    order = np.argsort(sp[:, depth_axis] * (1 if flip[2] else -1))
    shade = (80 + 150 * np.abs(sn[:, depth_axis])).astype(np.uint8)
    uv = px(sp[order])
    img[uv[:, 1], uv[:, 0]] = np.repeat(shade[order, None], 3, 1)
    if len(observed):
        uv = px(observed)
        for du in range(-1, 2):
            for dv in range(-1, 2):
                img[np.clip(uv[:, 1] + dv, 0, SIZE - 1), np.clip(uv[:, 0] + du, 0, SIZE - 1)] = (40, 90, 230)
    uv = px(keypoints)
    for du in range(-4, 5):
        for dv in range(-4, 5):
            img[np.clip(uv[:, 1] + dv, 0, SIZE - 1), np.clip(uv[:, 0] + du, 0, SIZE - 1)] = (220, 30, 30)
    return img


rows = []
for bundle in sys.argv[2:]:
    mesh = o3d.io.read_triangle_mesh(bundle + "/object.obj")
    mesh.compute_vertex_normals()
    observed = np.asarray(o3d.io.read_point_cloud(bundle + "/observed_points.ply").points)
    result = json.load(open(bundle + "/result.json"))
    keypoints = np.array([k["world"] for k in result["keypoints"]])
    # camera view (x right, y down), side (z right, y down), top (x right, z up)
    views = [panel(mesh, observed, keypoints, [0, 1], (False, False, False)),
             panel(mesh, observed, keypoints, [2, 1], (False, False, True)),
             panel(mesh, observed, keypoints, [0, 2], (False, True, False))]
    rows.append(np.hstack(views))
o3d.io.write_image(sys.argv[1], o3d.geometry.Image(np.ascontiguousarray(np.vstack(rows))))
