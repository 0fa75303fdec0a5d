#!/usr/bin/python3
"""keyshape's surface comparison (F@5mm and Chamfer from nearest distances both ways) beside Open3D 0.16's
compute_point_cloud_distance on the same points, one thread each.

The points: 20,000 sampled by area on each of two meshes, a true shape and a completion-like copy of it (moved,
scaled and noised), as eval compares them per frame. Prints each side's median milliseconds per comparison, the
ratio keyshape / Open3D and both F@5mm and Chamfer, which must agree.

  tools/bench/metrics_vs_open3d.py [--mesh PATH] [--points 20000] [--repeat 5]

Without --mesh the shape is Open3D's knot. Open3D is a reference here, never a dependency of keyshape.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--mesh", help="a mesh Open3D reads (default: a torus knot 0.2 m across)")
    parser.add_argument("--points", type=int, default=20000)
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--bench", default=os.path.join(ROOT, "build", "bench", "bench_metrics"))
    args = parser.parse_args()
    os.environ["OMP_NUM_THREADS"] = "1"
    import open3d as o3d
    o3d.utility.set_verbosity_level(o3d.utility.VerbosityLevel.Error)
    if args.mesh:
        mesh = o3d.io.read_triangle_mesh(args.mesh)
    else:
        mesh = o3d.geometry.TriangleMesh.create_torus(torus_radius=0.07, tube_radius=0.025, radial_resolution=60,
                                                      tubular_resolution=30)
    mesh.scale(0.2 / np.max(mesh.get_max_bound() - mesh.get_min_bound()), mesh.get_center())
    o3d.utility.random.seed(0)
    truth = np.asarray(mesh.sample_points_uniformly(args.points).points)
    rng = np.random.default_rng(0)
    other = np.asarray(mesh.sample_points_uniformly(args.points).points)
    predicted = (other - other.mean(0)) * 1.02 + other.mean(0) + [0.002, -0.001, 0.0015]
    predicted += rng.normal(0, 0.0015, predicted.shape)
    with tempfile.TemporaryDirectory() as tmp:
        a, b = os.path.join(tmp, "a.xyz"), os.path.join(tmp, "b.xyz")
        np.savetxt(a, predicted, fmt="%.9g")
        np.savetxt(b, truth, fmt="%.9g")
        ours = json.loads(subprocess.run([args.bench, a, b, "--repeat", str(args.repeat)], check=True,
                                         capture_output=True, text=True, env={**os.environ}).stdout)
    pa = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(predicted))
    pb = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(truth))
    times = []
    for _ in range(args.repeat):
        start = time.perf_counter()
        to_truth = np.asarray(pa.compute_point_cloud_distance(pb))
        to_predicted = np.asarray(pb.compute_point_cloud_distance(pa))
        times.append(1e3 * (time.perf_counter() - start))
    precision, recall = np.mean(to_truth <= 0.005), np.mean(to_predicted <= 0.005)
    fscore = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    chamfer = 0.5 * (to_truth.mean() + to_predicted.mean())
    theirs = float(np.median(times))
    print(f"points {len(predicted)} and {len(truth)}")
    print(f"keyshape CompareSurfaces   {ours['ms']:8.2f} ms   F@5mm {ours['fscore']:.6f}   Chamfer "
          f"{1e3 * ours['chamfer_m']:.4f} mm")
    print(f"Open3D point distances     {theirs:8.2f} ms   F@5mm {fscore:.6f}   Chamfer {1e3 * chamfer:.4f} mm")
    print(f"ratio keyshape / Open3D    {ours['ms'] / theirs:8.3f}")
    agree = abs(ours["fscore"] - fscore) < 1e-4 and abs(ours["chamfer_m"] - chamfer) < 1e-7
    if not agree:
        print("the two disagree", file=sys.stderr)
    return 0 if agree else 1


if __name__ == "__main__":
    sys.exit(main())
