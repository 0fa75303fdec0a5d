#!/usr/bin/python3
"""Peak memory (resident set) of reconstructing one long scan: keyshape reconstruct beside Open3D 0.16's
ScalableTSDFVolume (Debian python3-open3d) on the same frames, poses, voxel size, truncation and depth limit.

Runs, each in its own process, timed by GNU time (its "maximum resident set size"):
  keyshape reconstruct --refine none   fused at the scan's poses, as Open3D is
  keyshape reconstruct                 frame-to-model ICP (the default)
  keyshape reconstruct --refine none --max-memory M   a budget under what the scan needs: coarser voxels
  Open3D ScalableTSDFVolume            integrate every frame, extract the mesh
and prints peak RSS, the TSDF volume's own size, wall time and the ratio to Open3D.

  tools/bench/reconstruct_memory.py SCAN [--voxel 0.003] [--truncation 0.009] [--max-depth 1.5] [--budget-mb 40]

Make the scan with, e.g., build/keyshape simulate --frames 2000 --distractors 6 --out /tmp/mem/scans (640x480).
"""
import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import tsdf_vs_open3d  # noqa: E402  (the Open3D integration child)


def timed(command):
    """Runs `command` under GNU time; returns (peak RSS MB, wall s, stdout, stderr)."""
    start = time.perf_counter()
    child = subprocess.run(["/usr/bin/time", "-f", "peak_rss_kb=%M"] + command, capture_output=True, text=True)
    wall = time.perf_counter() - start
    match = re.search(r"peak_rss_kb=(\d+)", child.stderr)
    if child.returncode != 0:
        raise SystemExit("failed: %s\n%s" % (" ".join(command), child.stderr[-2000:]))
    return int(match.group(1)) / 1024, wall, child.stdout, child.stderr


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("scan")
    parser.add_argument("--voxel", type=float, default=0.003)
    parser.add_argument("--truncation", type=float, default=0.009)
    parser.add_argument("--max-depth", type=float, default=1.5)
    parser.add_argument("--budget-mb", type=float, default=40, help="--max-memory of the bounded run")
    parser.add_argument("--skip-icp", action="store_true", help="leave out the ICP run (the longest)")
    args = parser.parse_args()
    frames = json.load(open(os.path.join(args.scan, "scan.json")))["frames"]
    keyshape = os.path.join(ROOT, "build", "keyshape")
    common = ["--voxel-size", str(args.voxel), "--truncation", str(args.truncation), "--max-depth", str(args.max_depth)]
    work = tempfile.mkdtemp(prefix="recon-memory-")
    rows = []
    runs = [("keyshape --refine none", ["--refine", "none"]), ("keyshape (icp)", []),
            ("keyshape --refine none --max-memory %gM" % args.budget_mb,
             ["--refine", "none", "--max-memory", "%dM" % args.budget_mb])]
    if args.skip_icp:
        runs.pop(1)
    for name, extra in runs:
        # A copy of the scan's small files (frames by link), so that each run writes its own recon/.
        scan = os.path.join(work, "scan")
        shutil.rmtree(scan, ignore_errors=True)
        os.makedirs(scan)
        for entry in ("scan.json", "poses.txt"):
            shutil.copy(os.path.join(args.scan, entry), scan)
        for folder in ("rgb", "depth"):
            os.symlink(os.path.join(os.path.abspath(args.scan), folder), os.path.join(scan, folder))
        rss, wall, _, _ = timed([keyshape, "reconstruct", scan] + common + extra)
        report = json.load(open(os.path.join(scan, "recon", "report.json")))
        rows.append({"run": name, "peak_rss_mb": rss, "wall_s": wall, "volume_mb": report["memory_mb"],
                     "voxel_mm": 1e3 * report["voxel_size_m"], "blocks": report["blocks"],
                     "triangles": report["mesh"]["triangles"]})
        print(json.dumps(rows[-1]), flush=True)
    rss, wall, _, _ = timed([sys.executable, tsdf_vs_open3d.__file__, "--child", args.scan, "scalable", str(args.voxel),
                             str(args.truncation), str(args.max_depth), os.path.join(work, "open3d.ply")])
    rows.append({"run": "Open3D ScalableTSDFVolume", "peak_rss_mb": rss, "wall_s": wall, "volume_mb": None,
                 "voxel_mm": 1e3 * args.voxel, "blocks": None, "triangles": None})
    shutil.rmtree(work, ignore_errors=True)
    print("scan %s: %d frames; voxel %.1f mm, truncation %.1f mm, max depth %.2f m" %
          (args.scan, frames, 1e3 * args.voxel, 1e3 * args.truncation, args.max_depth))
    print("%-30s %12s %12s %10s %9s %10s %8s" % ("", "peak RSS MB", "volume MB", "voxel mm", "wall s", "triangles",
                                             "/ Open3D"))
    reference = rows[-1]["peak_rss_mb"]
    for r in rows:
        print("%-30s %12.0f %12s %10.1f %9.0f %10s %8.2f" % (
            r["run"], r["peak_rss_mb"], "-" if r["volume_mb"] is None else "%.0f" % r["volume_mb"], r["voxel_mm"],
            r["wall_s"], "-" if r["triangles"] is None else r["triangles"], r["peak_rss_mb"] / reference))
    print(json.dumps(rows))


if __name__ == "__main__":
    main()
