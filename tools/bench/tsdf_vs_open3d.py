#!/usr/bin/python3
"""keyshape's TSDF beside Open3D 0.16 (Debian python3-open3d) on the same scan, voxel size, truncation and depth limit.

Prints integration ms/frame and mesh-extraction time of keyshape, Open3D's ScalableTSDFVolume and its tensor
VoxelBlockGrid (CPU), the ratios to the faster Open3D path, and, for a simulated scan, the surface error of each
mesh against the true object (mean distance of mesh vertices near the object to its true surface).

  tools/bench/tsdf_vs_open3d.py SCAN [--voxel 0.005] [--truncation 0.02] [--max-depth 3.0] [--repeat 3]

Open3D is a reference here, never a dependency of keyshape. Each Open3D path runs in its own process, because
VoxelBlockGrid.extract_triangle_mesh can abort (docs/development.md, "Build notes").
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))


def load_scan(scan):
    info = json.load(open(os.path.join(scan, "scan.json")))
    poses = np.loadtxt(os.path.join(scan, "poses.txt"), ndmin=2)
    return info, poses


def pose_matrix(row):
    x, y, z, w = row[4:8]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                  [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                  [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = R, row[1:4]
    return T


def run_open3d(scan, path_name, voxel, truncation, max_depth, mesh_out):
    """Runs in a child process: integrates every frame with one Open3D path and writes its mesh."""
    import time
    import open3d as o3d
    import open3d.core as o3c
    info, poses = load_scan(scan)
    c = info["camera"]
    scale = c["depth_scale"]
    frames = [(os.path.join(scan, "rgb", "%06d.png" % i), os.path.join(scan, "depth", "%06d.png" % i))
              for i in range(info["frames"])]
    integrate = 0.0
    if path_name == "scalable":
        intrinsic = o3d.camera.PinholeCameraIntrinsic(c["width"], c["height"], c["fx"], c["fy"], c["cx"], c["cy"])
        volume = o3d.pipelines.integration.ScalableTSDFVolume(
            voxel_length=voxel, sdf_trunc=truncation, color_type=o3d.pipelines.integration.TSDFVolumeColorType.RGB8)
        for (color_path, depth_path), row in zip(frames, poses):
            rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
                o3d.io.read_image(color_path), o3d.io.read_image(depth_path), depth_scale=scale,
                depth_trunc=max_depth, convert_rgb_to_intensity=False)
            extrinsic = np.linalg.inv(pose_matrix(row))
            start = time.perf_counter()
            volume.integrate(rgbd, intrinsic, extrinsic)
            integrate += time.perf_counter() - start
        start = time.perf_counter()
        mesh = volume.extract_triangle_mesh()
        mesh_s = time.perf_counter() - start
        o3d.io.write_triangle_mesh(mesh_out, mesh)
        triangles = len(mesh.triangles)
    else:
        device = o3c.Device("CPU:0")
        intrinsic = o3c.Tensor([[c["fx"], 0, c["cx"]], [0, c["fy"], c["cy"]], [0, 0, 1]], o3c.float64)
        grid = o3d.t.geometry.VoxelBlockGrid(("tsdf", "weight", "color"), (o3c.float32, o3c.float32, o3c.float32),
                                             ((1), (1), (3)), voxel, 8, 200000, device)
        for (color_path, depth_path), row in zip(frames, poses):
            depth = o3d.t.io.read_image(depth_path).to(device)
            color = o3d.t.io.read_image(color_path).to(device)
            extrinsic = o3c.Tensor(np.linalg.inv(pose_matrix(row)), o3c.float64)
            start = time.perf_counter()
            blocks = grid.compute_unique_block_coordinates(depth, intrinsic, extrinsic, scale, max_depth, truncation / voxel)
            grid.integrate(blocks, depth, color, intrinsic, extrinsic, scale, max_depth, truncation / voxel)
            integrate += time.perf_counter() - start
        # Integration's figure first: extract_triangle_mesh can abort the process (docs/development.md, "Build notes").
        print(json.dumps({"integrate_ms_per_frame": 1e3 * integrate / len(frames)}), flush=True)
        start = time.perf_counter()
        mesh = grid.extract_triangle_mesh()
        mesh_s = time.perf_counter() - start
        legacy = mesh.to_legacy()
        o3d.io.write_triangle_mesh(mesh_out, legacy)
        triangles = len(legacy.triangles)
    print(json.dumps({"integrate_ms_per_frame": 1e3 * integrate / len(frames), "mesh_ms": 1e3 * mesh_s,
                      "triangles": triangles}))


def surface_error(mesh_path, truth_path):
    """Mean distance (m) from mesh vertices within 1 cm of the true object (and above the table) to its surface."""
    import open3d as o3d
    truth = o3d.io.read_triangle_mesh(truth_path)
    truth_points = truth.sample_points_uniformly(400000)
    samples = np.asarray(truth_points.points)
    vertices = np.asarray(o3d.io.read_triangle_mesh(mesh_path).vertices)
    low, high = samples.min(0) - 0.01, samples.max(0) + 0.01
    near = vertices[np.all((vertices > low) & (vertices < high), axis=1) & (vertices[:, 2] > 0.003)]
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(near))
    distances = np.asarray(cloud.compute_point_cloud_distance(truth_points))
    distances = distances[distances < 0.01]  # vertices of distractors or the table near the box are not the object
    return float(distances.mean()) if len(distances) else float("nan")


def median_run(runs):
    """The first run's fields with each timing replaced by its median over the runs."""
    result = dict(runs[0])
    for key in ("integrate_ms_per_frame", "mesh_ms", "prepare_ms_per_frame", "allocate_ms_per_frame", "fuse_ms_per_frame"):
        values = sorted(r[key] for r in runs if key in r)
        if values:
            result[key] = values[len(values) // 2]
    result["runs"] = len(runs)
    return result


def main():
    if len(sys.argv) > 1 and sys.argv[1] == "--child":
        run_open3d(sys.argv[2], sys.argv[3], float(sys.argv[4]), float(sys.argv[5]), float(sys.argv[6]), sys.argv[7])
        return
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scan")
    parser.add_argument("--voxel", type=float, default=0.005)
    parser.add_argument("--truncation", type=float, default=0.02)
    parser.add_argument("--max-depth", type=float, default=3.0)
    parser.add_argument("--repeat", type=int, default=3, help="runs of each path, interleaved; medians are reported")
    args = parser.parse_args()
    work = tempfile.mkdtemp(prefix="tsdf-bench-")
    runs = {"keyshape": [], "scalable": [], "voxelblockgrid": []}
    meshes = {name: os.path.join(work, name + ".ply") for name in runs}
    # Interleaved, so that a slow spell of a shared machine falls on every path alike.
    for _ in range(max(1, args.repeat)):
        out = subprocess.run([os.path.join(ROOT, "build", "bench", "bench_tsdf"), args.scan, str(args.voxel),
                              str(args.truncation), str(args.max_depth), meshes["keyshape"]],
                             capture_output=True, text=True, check=True)
        runs["keyshape"].append(json.loads(out.stdout))
        for name in ("scalable", "voxelblockgrid"):
            child = subprocess.run([sys.executable, __file__, "--child", args.scan, name, str(args.voxel),
                                    str(args.truncation), str(args.max_depth), meshes[name]], capture_output=True,
                                   text=True)
            if child.returncode != 0:
                result = {"failed": (child.stderr.strip().splitlines() or ["exit %d" % child.returncode])[-1]}
                lines = child.stdout.strip().splitlines()
                if lines:  # it got as far as integrating
                    result.update(json.loads(lines[-1]))
            else:
                result = json.loads(child.stdout.strip().splitlines()[-1])
            runs[name].append(result)
    results = {name: median_run(r) for name, r in runs.items()}
    truth = os.path.join(args.scan, "truth", "object.ply")
    if os.path.exists(truth):
        for name, path in meshes.items():
            if "failed" not in results[name]:
                results[name]["object_surface_error_mm"] = 1e3 * surface_error(path, truth)
    integrated = [r for n, r in results.items() if n != "keyshape" and "integrate_ms_per_frame" in r]
    meshed = [r for n, r in results.items() if n != "keyshape" and "failed" not in r]
    print("scan %s, voxel %.4f m, truncation %.4f m, max depth %.2f m, %d frames, medians of %d interleaved runs" %
          (args.scan, args.voxel, args.truncation, args.max_depth, results["keyshape"]["frames"], args.repeat))
    print("%-16s %14s %12s %12s %18s" % ("", "integrate ms/f", "mesh ms", "triangles", "object error mm"))
    for name, r in results.items():
        if "failed" in r:
            integrate = "%.1f" % r["integrate_ms_per_frame"] if "integrate_ms_per_frame" in r else "-"
            print("%-16s %14s   failed: %s" % (name, integrate, r["failed"][:100]))
            continue
        print("%-16s %14.1f %12.1f %12d %18s" % (name, r["integrate_ms_per_frame"], r["mesh_ms"], r["triangles"],
                                                 "%.2f" % r["object_surface_error_mm"] if "object_surface_error_mm" in r else "-"))
    k = results["keyshape"]
    if integrated:
        print("ratio keyshape / faster Open3D: integration %.3f" %
              (k["integrate_ms_per_frame"] / min(r["integrate_ms_per_frame"] for r in integrated)))
    if meshed:
        note = "" if len(meshed) == len(integrated) else " (of the paths that extracted a mesh)"
        print("ratio keyshape / faster Open3D: mesh extraction %.3f%s" % (k["mesh_ms"] / min(r["mesh_ms"] for r in meshed), note))
    print(json.dumps(results))


if __name__ == "__main__":
    main()
