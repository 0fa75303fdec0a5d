#!/usr/bin/env python3
"""Whether a demo's completions leave the true mug's free space free: the cavity's axis and the handle's hole.

  tools/bench/free_space.py DEMO

For each planner bundle in DEMO/infer (`keyshape demo --out DEMO`), the simulator's true mesh and keypoints of its
scan are moved into the bundle's world by the frame's true pose and the pose infer used. The true cavity's axis runs
from the rim (top_center) down to 10 mm above the true floor (the highest vertex near the axis), probed every
0.5 mm; the true handle hole's centre is the middle of the free gap between the body's wall and the handle, on the
line from the axis out through handle_center, at its height. Each is checked against the decoded geometry two ways:
the decoded field's occupied cells (object_points.ply, cells of the bundle's grid above the decode level), and the
collision mesh (object_collision.obj, the surface moved out by the collision margin; a ray-parity test, which needs
it closed). Needs Debian's python3-numpy and python3-open3d (to read the files).
"""
import json, os, sys
import numpy as np
import open3d as o3d

demo = sys.argv[1]

def pose_from_tum(path, frame):
    for line in open(path):
        v = line.split()
        if int(v[0]) == frame:
            t = np.array(list(map(float, v[1:4]))); q = np.array(list(map(float, v[4:8])))  # qx qy qz qw
            R = o3d.geometry.get_rotation_matrix_from_quaternion([q[3], q[0], q[1], q[2]])
            T = np.eye(4); T[:3, :3] = R; T[:3, 3] = t
            return T
    raise SystemExit(f"{path}: no frame {frame}")

def inside_mesh(mesh, points):
    """Whether each point is inside a closed mesh: the parity of one ray's crossings (Moller-Trumbore). Open3D's
    RaycastingScene gave no inside at all here (Debian's 0.16 build: cast_rays returns inf)."""
    v = np.asarray(mesh.vertices); t = np.asarray(mesh.triangles)
    a, b, c = v[t[:, 0]], v[t[:, 1]], v[t[:, 2]]
    e1, e2 = b - a, c - a
    d = np.array([0.5773, 0.5774, 0.5775]); d /= np.linalg.norm(d)
    h = np.cross(d, e2); det = (e1 * h).sum(1)
    ok = np.abs(det) > 1e-15
    out = []
    for p in points:
        s_ = p - a
        u = (s_ * h).sum(1) / np.where(ok, det, 1)
        q = np.cross(s_, e1)
        w = (q * d).sum(1) / np.where(ok, det, 1)
        dist = (e2 * q).sum(1) / np.where(ok, det, 1)
        hit = ok & (u >= 0) & (w >= 0) & (u + w <= 1) & (dist > 0)
        out.append(hit.sum() % 2 == 1)
    return np.array(out)

def verdict(blocked, steps):
    if not blocked.any():
        return "free"
    first = 1e3 * steps[:len(blocked)][blocked][0]
    return f"blocked {100 * blocked.mean():.0f} % (from {first:.0f} mm below the rim)"


for scan in sorted(os.listdir(os.path.join(demo, "infer"))):
    bundle = os.path.join(demo, "infer", scan)
    result = json.load(open(os.path.join(bundle, "result.json")))
    frame = int(result["source"].split()[-1])
    T_wc_used = np.array(result["T_world_camera"])
    truth = os.path.join(demo, "scans", scan, "truth")
    T_wc_true = pose_from_tum(os.path.join(truth, "poses.txt"), frame)
    true_mesh = o3d.io.read_triangle_mesh(os.path.join(truth, "object.ply"))
    kp = {k["name"]: np.array(k["world"]) for k in json.load(open(os.path.join(truth, "keypoints.json")))["keypoints"]}
    # The true axis, from the rim (top_center) down to the floor: the first point inside the true mesh.
    top, bottom = kp["top_center"], kp["bottom_center"]
    axis = (bottom - top) / np.linalg.norm(bottom - top)
    steps = np.arange(0, np.linalg.norm(bottom - top) + 1e-9, 0.0005)
    line = top + steps[:, None] * axis
    # The true floor: the highest vertex near the axis below the rim (the revolved mesh leaves a pin hole on the axis,
    # so a parity test along it is blind).
    v = np.asarray(true_mesh.vertices)
    along = (v - top) @ axis
    radial = np.linalg.norm((v - top) - along[:, None] * axis, axis=1)
    floor = along[(radial < 0.008) & (along > 0.005)].min()
    probe = line[steps <= floor - 0.010]
    # The true handle hole's centre: along the line from the axis out through handle_center (a point on the handle),
    # at its height, the middle of the free gap between the body's wall and the handle.
    handle = kp["handle_center"]
    foot = top + ((handle - top) @ axis) * axis
    out = (handle - foot) / np.linalg.norm(handle - foot)
    radii = np.arange(0, np.linalg.norm(handle - foot) + 0.02, 0.0005)
    solid = inside_mesh(true_mesh, foot + radii[:, None] * out)
    wall_end = np.argmax(solid) + np.argmax(~solid[np.argmax(solid):])  # first free radius past the body's wall
    gap_end = wall_end + np.argmax(solid[wall_end:])                    # where the handle begins
    hole = foot + 0.5 * (radii[wall_end] + radii[gap_end]) * out
    hole_in_true = bool(inside_mesh(true_mesh, hole[None])[0])
    gap_mm = 1e3 * (radii[gap_end] - radii[wall_end])
    # World (truth) -> the frame's camera (true pose) -> the world of the bundle (the pose infer used).
    T = T_wc_used @ np.linalg.inv(T_wc_true)
    to_bundle = lambda p: (T[:3, :3] @ p.T).T + T[:3, 3]
    row = [scan, f"frame {frame}", f"floor {1e3 * floor:.0f} mm below the rim", f"axis probed {len(probe)} points"]
    # The occupied cells (object_points.ply: the decoded field's cell centres above the level).
    cells = np.asarray(o3d.io.read_point_cloud(os.path.join(bundle, "object_points.ply")).points)
    cell = result["grid"]["voxel_m"]
    def in_cells(points):
        return np.array([(np.abs(cells - q).max(axis=1) <= cell / 2 + 1e-6).any() for q in points])
    blocked = in_cells(to_bundle(probe))
    row.append(f"cells: axis {verdict(blocked, steps)}, "
               f"handle hole {'blocked' if in_cells(to_bundle(hole[None]))[0] else 'free'}")
    mesh = o3d.io.read_triangle_mesh(os.path.join(bundle, "object_collision.obj"))
    if not mesh.is_watertight():
        row.append("collision mesh: not closed, no inside to test")
    else:
        blocked = inside_mesh(mesh, to_bundle(probe))
        hole_blocked = bool(inside_mesh(mesh, to_bundle(hole[None]))[0])
        hole_word = "blocked" if hole_blocked else "free"
        row.append(f"collision mesh: axis {verdict(blocked, steps)}, handle hole {hole_word}")
    row.append(f"(the hole's centre is {'inside' if hole_in_true else 'outside'} the true mesh; gap {gap_mm:.0f} mm)")
    print(" | ".join(row))
