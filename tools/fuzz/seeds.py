#!/usr/bin/env python3
"""Writes the fuzz targets' seed corpus, tests/fuzz/corpus/<target>/: small valid files of each format, written by
tools other than keyshape where there are any (numpy's savez_compressed, Open3D's image and mesh writers), by hand
from keyshape's own outputs otherwise. Run with Debian's python3 (numpy, open3d):
    /usr/bin/python3 tools/fuzz/seeds.py
Byte prefixes follow the targets' conventions (see each tests/fuzz/fuzz_*.cpp)."""
import io
import json
import os
import struct
import sys
import tempfile
import zlib

import numpy as np
import open3d as o3d

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "tests", "fuzz", "corpus")
KEYPOINTS = ["bottom_center", "top_center", "handle_center"]


def put(target, name, data):
    folder = os.path.join(ROOT, target)
    os.makedirs(folder, exist_ok=True)
    if isinstance(data, str):
        data = data.encode()
    with open(os.path.join(folder, name), "wb") as out:
        out.write(data)


def o3d_bytes(write, suffix):
    """Bytes of a file that an Open3D writer wrote to a temporary path."""
    with tempfile.TemporaryDirectory() as folder:
        path = os.path.join(folder, "file" + suffix)
        assert write(path), path
        with open(path, "rb") as f:
            return f.read()


def scan_json():
    camera = {"cx": 319.5, "cy": 239.5, "depth_scale": 1000.0, "distortion": [0.0] * 5, "fx": 525.0, "fy": 525.0,
              "height": 480, "width": 640}
    info = {"camera": camera, "category": "mug", "format": "keyshape-scan", "frames": 40, "pose_source": "kinematics",
            "source": "keyshape simulate mug scene 0", "version": 1}
    put("scan_json", "simulated.json", json.dumps(info, indent=2))
    camera.update({"distortion": [0.2624, -0.9531, -0.0054, 0.0026, 1.1633], "depth_scale": 5000.0})
    info.update({"camera": camera, "pose_source": "mocap", "category": "", "source": "tum rgbd_dataset_freiburg1_xyz"})
    put("scan_json", "tum.json", json.dumps(info))


def poses():
    put("poses", "scan.txt", "0 -0.358 -0.161 0.670 -0.786 0.563 -0.154 0.202\n"
                             "1 -0.356 -0.211 0.656 -0.814 0.523 -0.142 0.208\n")
    put("poses", "tum.txt", "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n"
                            "1305031098.6659 1.3563 0.6305 1.6380 0.6132 0.5962 -0.3311 -0.3986\n"
                            "1305031098.6758 1.3543 0.6306 1.6360 0.6129 0.5966 -0.3316 -0.3980\n")


def import_plan():
    # First byte: format (0 tum, 1 7scenes, 2 redwood) + 3 * the file it replaces; contents as the harness's.
    contents = [
        ["# colour\n1.0 rgb/1.png\n1.1 rgb/2.png\n", "# depth\n1.0 depth/1.png\n1.1 depth/2.png\n",
         "# truth\n1.0 0 0 0 0 0 0 1\n1.1 0.1 0 0 0 0 0.0998 0.995\n",
         "%YAML:1.0\nCamera.fx: 525.0\nCamera.fy: 525.0\nCamera.cx: 319.5\nCamera.cy: 239.5\nDepthMapFactor: 5000.0\n"],
        ["585 0 320\n0 585 240\n0 0 1\n", "1 0 0 0.1\n0 1 0 0\n0 0 1 0\n0 0 0 1\n"],
        ["0 0 1\n1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n",
         json.dumps({"width": 640, "height": 480, "intrinsic_matrix": [525, 0, 0, 0, 525, 0, 319.5, 239.5, 1]})],
    ]
    for f, files in enumerate(contents):
        for i, text in enumerate(files):
            put("import_plan", f"format{f}_file{i}", bytes([f + 3 * i]) + text.encode())


def image():
    # First byte: reader (0 colour, 1 depth, 2 mask) + 3 * extension (0 .png, 1 .jpg, 2 .ppm).
    rng = np.random.default_rng(0)
    color = o3d.geometry.Image(rng.integers(0, 255, (6, 8, 3), dtype=np.uint8))
    depth = o3d.geometry.Image(rng.integers(0, 3000, (6, 8), dtype=np.uint16))
    mask = o3d.geometry.Image((rng.random((6, 8)) > 0.5).astype(np.uint8) * 255)
    put("image", "color.png", bytes([0]) + o3d_bytes(lambda p: o3d.io.write_image(p, color), ".png"))
    put("image", "color.jpg", bytes([3]) + o3d_bytes(lambda p: o3d.io.write_image(p, color, 90), ".jpg"))
    put("image", "color.ppm", bytes([6]) + b"P6\n8 6\n255\n" + np.asarray(color).tobytes())
    put("image", "depth.png", bytes([1]) + o3d_bytes(lambda p: o3d.io.write_image(p, depth), ".png"))
    put("image", "mask.png", bytes([2]) + o3d_bytes(lambda p: o3d.io.write_image(p, mask), ".png"))


def mesh():
    # First byte: extension (0 .ply, 1 .obj, 2 .stl, 3 .off).
    box = o3d.geometry.TriangleMesh.create_box(0.1, 0.08, 0.06)
    box.compute_vertex_normals()
    box.paint_uniform_color([0.8, 0.2, 0.1])
    for code, suffix, ascii_ in [(0, ".ply", False), (0, ".ply", True), (1, ".obj", True), (2, ".stl", False),
                                 (3, ".off", True)]:
        data = o3d_bytes(lambda p: o3d.io.write_triangle_mesh(p, box, write_ascii=ascii_), suffix)
        put("mesh", f"box{suffix}" + ("_ascii" if ascii_ and suffix == ".ply" else ""), bytes([code]) + data)


def dataset_json():
    files = [{"crc32": "71dafc5e", "instance": f"mug_{i:04d}", "path": f"samples/mug_{i:04d}.npz", "samples": 40,
              "scan": f"mug_{i:04d}", "split": split} for i, split in enumerate(["train", "val", "test"])]
    info = {"category": "mug", "failed": [{"scan": "mug_0009", "reason": "the handle has no outer branch"}], "files": files,
            "format": "keyshape-dataset",
            "grid": {"axes": "camera axes", "encoding": "partial: 0 unknown, 1 free, 2 occupied", "extent_m": 0.24,
                     "front_margin": 0.15, "resolution": 32, "distance_band_m": 0.001875,
                     "distance_truncation_m": 0.015, "point_samples": 2048},
            "keypoint_names": KEYPOINTS, "samples": 120,
            "splits": {"train": ["mug_0000"], "val": ["mug_0001"], "test": ["mug_0002"]}, "version": 3}
    put("dataset_json", "three_scans.json", json.dumps(info, indent=2))
    info.update({"files": [], "samples": 0, "failed": []})
    put("dataset_json", "empty.json", json.dumps(info))


def sample_file():
    # First byte: the sample count dataset.json claims; the grid is 4^3 with 3 keypoints, truncation 0.1 m, 5 points.
    rng = np.random.default_rng(1)
    for n in (1, 2):
        T = np.tile(np.eye(4, dtype=np.float32), (n, 1, 1))
        T[:, 2, 3] = 0.6
        arrays = {"partial": rng.integers(0, 3, (n, 4, 4, 4), dtype=np.uint8),
                  "occupancy": rng.integers(0, 2, (n, 4, 4, 4), dtype=np.uint8),
                  "distance": ((rng.random((n, 4, 4, 4)) * 2 - 1) * 0.1).astype(np.float16),
                  "points": (rng.random((n, 5, 3)) * 0.2).astype(np.float16),
                  "point_distance": ((rng.random((n, 5)) * 2 - 1) * 0.1).astype(np.float16),
                  "T_camera_grid": T,
                  "keypoints_grid": rng.random((n, 3, 3), dtype=np.float32) * 0.2,
                  "keypoints_valid": np.ones((n, 3), dtype=np.uint8),
                  "frame": np.arange(n, dtype=np.int32)}
        for compressed in (True, False):
            out = io.BytesIO()
            (np.savez_compressed if compressed else np.savez)(out, **arrays)
            put("sample_file", f"n{n}_{'deflated' if compressed else 'stored'}.npz", bytes([n]) + out.getvalue())


def frame_labels():
    keypoints = [{"camera": [0.0116, 0.0468, 0.7489], "depth": 0.7489, "in_image": True, "name": "bottom_center",
                  "pixel": [327.65, 272.30], "visible": False},
                 {"camera": [0.0115, -0.0141, 0.6429], "depth": 0.6429, "in_image": True, "name": "top_center",
                  "pixel": [328.92, 228.0], "visible": True}]
    frame = {"bbox_obj": [293, 197, 72, 105], "bbox_visib": [293, 197, 72, 105], "index": 0, "keypoints": keypoints,
             "px_count_all": 6163, "px_count_visib": 6139, "visib_fract": 0.9961}
    second = dict(frame, index=1, bbox_visib=[0, 0, 0, 0], px_count_visib=0, visib_fract=0.0,
                  keypoints=[{k: v for k, v in p.items() if k != "visible"} for p in keypoints])
    put("frame_labels", "label.json", json.dumps({"frames": [frame, second]}, indent=1))
    put("frame_labels", "empty.json", json.dumps({"frames": []}))


def tsdf():
    # "KSTSDF\0\0", version 1, block side 8, voxel size, truncation, min and max depth, max weight, edge jump, block
    # count, then per block int32 x, y, z and 512 voxels (int16 tsdf, uint16 weight, 3 x uint8 rgb, pad).
    def volume(blocks):
        out = b"KSTSDF\0\0" + struct.pack("<II6fQ", 1, 8, 0.004, 0.012, 0.1, 3.0, 64.0, 0.05, len(blocks))
        for index, level in blocks:
            voxels = np.zeros(512, dtype=[("tsdf", "<i2"), ("weight", "<u2"), ("rgb", "u1", 3), ("pad", "u1")])
            voxels["tsdf"] = np.linspace(-level, level, 512).astype(np.int16)
            voxels["weight"] = 3
            voxels["rgb"] = [120, 60, 30]
            out += struct.pack("<3i", *index) + voxels.tobytes()
        return out
    put("tsdf", "empty.tsdf", volume([]))
    put("tsdf", "two_blocks.tsdf", volume([((0, 0, 0), 30000), ((-1, 2, 5), 12000)]))


def model_metadata():
    info = {"category": "mug", "dataset": {"checksum": "8f6f3262", "path": "/tmp/demo/dataset"},
            "format": "keyshape-model", "grid": {"extent_m": 0.24, "front_margin": 0.15, "resolution": 32},
            "input": "partial: uint8 [B, R, R, R]", "keypoint_names": KEYPOINTS, "keyshape_version": "0.1.0",
            "metrics": {"epoch": 6, "val_iou": 0.71}}
    put("model_metadata", "export.json", json.dumps(info, indent=2))
    info.pop("category")
    info["grid"]["resolution"] = 2
    put("model_metadata", "small.json", json.dumps(info))


def keypoint_file():
    # First byte: 0 JSON, 1 YAML.
    points = [{"name": n, "world": [0.01 * i, -0.02, 0.05 * i]} for i, n in enumerate(KEYPOINTS)]
    put("keypoint_file", "world.json", bytes([0]) + json.dumps({"frame": "world", "keypoints": points}).encode())
    T = [1, 0, 0, 0.1, 0, 1, 0, 0.2, 0, 0, 1, 0, 0, 0, 0, 1]
    put("keypoint_file", "object_map.json", bytes([0]) + json.dumps(
        {"frame": "object", "T_world_object": T, "keypoints": {n: [0, 0, 0.01 * i] for i, n in enumerate(KEYPOINTS)}}
    ).encode())
    yaml = "%YAML:1.0\nframe: world\nkeypoints:\n" + "".join(
        f"  - {{ name: {n}, world: [ {0.01 * i}, -0.02, {0.05 * i} ] }}\n" for i, n in enumerate(KEYPOINTS))
    put("keypoint_file", "world.yaml", bytes([1]) + yaml.encode())


def scene():
    # The model of a bundle's object.sdf (keyshape infer), its collision mesh the harness's cup.obj; and a small world
    # as the task scenes are made: a table, a container's floor and one stave, its task frame.
    put("scene", "object.sdf", """<?xml version="1.0"?>
<sdf version="1.7">
  <model name="mug">
    <link name="mug_body">
      <inertial><pose>0.01 0.02 0.04 0 0 0</pose><mass>0.3</mass>
        <inertia><ixx>0.0005</ixx><ixy>0</ixy><ixz>0</ixz><iyy>0.0004</iyy><iyz>0</iyz><izz>0.0005</izz></inertia>
      </inertial>
      <visual name="visual"><geometry><mesh><uri>cup.obj</uri></mesh></geometry></visual>
      <collision name="collision"><geometry><mesh><uri>cup.obj</uri></mesh></geometry></collision>
    </link>
  </model>
</sdf>
""")
    put("scene", "container.sdf", """<?xml version="1.0"?>
<sdf version="1.7">
  <world name="mug_in_container">
    <model name="table"><static>true</static><pose>0 0 -0.025 0 0 0</pose>
      <link name="top"><collision name="support_top"><geometry><box><size>1.2 0.8 0.05</size></box></geometry>
      </collision></link></model>
    <model name="container"><static>true</static><pose>0.05 0.32 0 0 0 0.3</pose>
      <frame name="place"><pose>0 0 0.006 0 0 0</pose></frame>
      <link name="body">
        <collision name="support_floor"><pose>0 0 0.003 0 0 0</pose>
          <geometry><cylinder><radius>0.09</radius><length>0.006</length></cylinder></geometry></collision>
        <collision name="wall_0"><pose>0.085 0 0.036 0 0 0</pose>
          <geometry><box><size>0.01 0.018 0.06</size></box></geometry></collision>
        <collision name="post"><pose>0 0.2 0.1 0 1.5707963 0</pose>
          <geometry><capsule><radius>0.01</radius><length>0.1</length></capsule></geometry></collision>
        <collision name="knob"><pose>0 -0.2 0.1 0 0 0</pose><geometry><sphere><radius>0.02</radius></sphere></geometry>
        </collision>
      </link>
    </model>
  </world>
</sdf>
""")


if __name__ == "__main__":
    for make in (scan_json, poses, import_plan, image, mesh, dataset_json, sample_file, frame_labels, tsdf,
                 model_metadata, keypoint_file, scene):
        make()
    count = sum(len(files) for _, _, files in os.walk(ROOT))
    print(f"seeds: {count} files in {os.path.relpath(ROOT)}", file=sys.stderr)
