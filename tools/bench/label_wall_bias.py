#!/usr/bin/env python3
"""The label mesh's bias against the truth, face by face, on simulated mug scans.

  tools/bench/label_wall_bias.py SCAN... [--mesh label|recon]

For each scan the label mesh (label/object.ply, or with --mesh recon the fused scene's mesh recon/scene.ply cut to
the object's surroundings) is moved by the rigid transform that best maps the refined camera positions onto the
true ones (recon/poses_refined.txt -> truth/poses.txt, as ATE aligns them), and 200,000 points spread over it get
their signed distance to the true mesh (positive outside; Open3D's RaycastingScene). Each point is assigned the face
of the truth it is nearest to, by that face's normal and the mug's axis (truth/keypoints.json bottom_center ->
top_center): outer wall (normal away from the axis), inner wall (towards it), rim and floor (normal up), bottom
(normal down). Prints the mean and median signed distance per face in millimetres, and the share within 2 mm.
Needs Debian's python3-numpy and python3-open3d.
"""
import argparse
import json
import os

import numpy as np
import open3d as o3d


def read_tum(path):
    rows = [l.split() for l in open(path) if l.strip() and not l.startswith("#")]
    return np.array([[float(x) for x in r[1:4]] for r in rows])


def rigid(a, b):
    """R, t minimising |R a + t - b| (Horn / Umeyama without scale)."""
    ca, cb = a.mean(0), b.mean(0)
    u, _, vt = np.linalg.svd((a - ca).T @ (b - cb))
    d = np.sign(np.linalg.det(vt.T @ u.T))
    r = vt.T @ np.diag([1, 1, d]) @ u.T
    return r, cb - r @ ca


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scans", nargs="+")
    parser.add_argument("--mesh", choices=["label", "recon"], default="label")
    args = parser.parse_args()
    faces = ["outer wall", "inner wall", "rim and floor", "bottom"]
    print("| scan | " + " | ".join(f"{f} mean / median mm" for f in faces) + " | within 2 mm |")
    print("|---|" + "---|" * (len(faces) + 1))
    for scan in args.scans:
        truth = o3d.io.read_triangle_mesh(os.path.join(scan, "truth", "object.ply"))
        keypoints = {k["name"]: np.array(k["world"]) for k in json.load(open(os.path.join(scan, "truth", "keypoints.json")))["keypoints"]}
        bottom, top = keypoints["bottom_center"], keypoints["top_center"]
        axis = (top - bottom) / np.linalg.norm(top - bottom)
        r, t = rigid(read_tum(os.path.join(scan, "recon", "poses_refined.txt")), read_tum(os.path.join(scan, "truth", "poses.txt")))
        if args.mesh == "label":
            mesh = o3d.io.read_triangle_mesh(os.path.join(scan, "label", "object.ply"))
        else:
            mesh = o3d.io.read_triangle_mesh(os.path.join(scan, "recon", "scene.ply"))
        mesh.rotate(r, center=(0, 0, 0))
        mesh.translate(t)
        points = np.asarray(mesh.sample_points_uniformly(200000).points)
        if args.mesh == "recon":  # the object's surroundings: within 2 cm of the truth
            scene = o3d.t.geometry.RaycastingScene()
            scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(truth))
            near = scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy() < 0.02
            points = points[near]
        scene = o3d.t.geometry.RaycastingScene()
        scene.add_triangles(o3d.t.geometry.TriangleMesh.from_legacy(truth))
        query = o3d.core.Tensor(points.astype(np.float32))
        signed = scene.compute_signed_distance(query).numpy()  # Open3D: negative inside, positive outside
        closest = scene.compute_closest_points(query)
        truth.compute_triangle_normals()
        normals = np.asarray(truth.triangle_normals)[closest["primitive_ids"].numpy()]
        nearest = closest["points"].numpy()
        radial = nearest - bottom - np.outer((nearest - bottom) @ axis, axis)
        radial /= np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-9)
        along, across = normals @ axis, np.sum(normals * radial, axis=1)
        kinds = [across > 0.7, across < -0.7, along > 0.7, along < -0.7]
        cells = []
        for kind in kinds:
            d = 1e3 * signed[kind]
            cells.append(f"{d.mean():+.2f} / {np.median(d):+.2f} ({kind.sum()})" if d.size else "-")
        within = np.mean(np.abs(signed) < 0.002)
        print(f"| {os.path.basename(scan.rstrip('/'))} | " + " | ".join(cells) + f" | {100 * within:.0f} % |")


if __name__ == "__main__":
    main()
