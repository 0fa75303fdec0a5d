#!/usr/bin/env python3
"""Label and completion quality per viewpoint band, on scans simulated with `--viewpoints varied`.

  tools/bench/viewpoint_bands.py --scans SCANS --dataset DS METRICS.json...

SCANS holds the scans (each truth/scene.json records the path it drew), DS the dataset built from them (its
dataset.json lists the scans that failed to build, and why), METRICS the `keyshape eval` outputs over its splits
(their per_scan blocks, scored against the truth). Prints one row per scan, then the means per elevation band of
the scan's lowest view. The label's quality is its visible masks' IoU against truth/masks (median over frames).
Needs Debian's python3-numpy and python3-open3d (to read the PNGs).
"""
import argparse
import json
import os

import numpy as np
import open3d as o3d

BANDS = [("low (lowest view below 30 deg)", 0, 30), ("middle (30-50 deg)", 30, 50), ("high only (50 deg and up)", 50, 91)]


def mask_iou(scan):
    ious = []
    for name in sorted(os.listdir(os.path.join(scan, "label", "masks"))):
        a = np.asarray(o3d.io.read_image(os.path.join(scan, "label", "masks", name))) > 0
        b = np.asarray(o3d.io.read_image(os.path.join(scan, "truth", "masks", name))) > 0
        ious.append((a & b).sum() / max(1, (a | b).sum()))
    return float(np.median(ious))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--scans", required=True)
    parser.add_argument("--dataset", required=True)
    parser.add_argument("metrics", nargs="+")
    args = parser.parse_args()
    scored = {}
    for path in args.metrics:
        metrics = json.load(open(path))
        if not metrics.get("against_truth"):
            raise SystemExit(f"{path}: not scored against the truth")
        for entry in metrics["per_scan"]:
            scored[entry["scan"]] = entry
    failed = {f["scan"]: f["reason"] for f in json.load(open(os.path.join(args.dataset, "dataset.json")))["failed"]}
    rows = []
    for scan in sorted(os.listdir(args.scans)):
        path = os.path.join(args.scans, scan)
        if not os.path.isfile(os.path.join(path, "truth", "scene.json")):
            continue
        path_drawn = json.load(open(os.path.join(path, "truth", "scene.json")))["trajectory"]
        row = {"scan": scan, "trajectory": path_drawn, "failed": failed.get(scan)}
        if scan in scored:
            truth = scored[scan]["truth"]
            row.update(mask_iou=mask_iou(path), fscore=truth["fscore_5mm"], chamfer=truth["chamfer_mm"],
                       handle=truth["keypoint_mm"].get("handle_center"), samples=scored[scan]["samples"])
        rows.append(row)
    print("| scan | frames | elevation deg | distance m | sweep deg | mask IoU | F@5mm | Chamfer mm | handle mm |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        t = r["trajectory"]
        head = (f"| {r['scan']} | {t['frames']} | {t['elevation_deg'][0]:.0f}-{t['elevation_deg'][1]:.0f} | "
                f"{t['distance_m'][0]:.2f}-{t['distance_m'][1]:.2f} | {t['sweep_deg']:.0f} |")
        if r["failed"]:
            print(head + f" failed: {r['failed']} | - | - | - |")
        elif "fscore" in r:
            print(head + f" {r['mask_iou']:.3f} | {r['fscore']:.3f} | {r['chamfer']:.2f} | {r['handle']:.1f} |")
    print()
    print("| lowest view | scans | built | mask IoU | F@5mm | Chamfer mm | handle mm |")
    print("|---|---|---|---|---|---|---|")
    for name, low, high in BANDS:
        band = [r for r in rows if low <= r["trajectory"]["elevation_deg"][0] < high]
        built = [r for r in band if "fscore" in r]
        if not band:
            continue
        means = [np.mean([r[k] for r in built]) if built else float("nan") for k in ("mask_iou", "fscore", "chamfer", "handle")]
        print(f"| {name} | {len(band)} | {len(built)} | {means[0]:.3f} | {means[1]:.3f} | {means[2]:.2f} | {means[3]:.1f} |")


if __name__ == "__main__":
    main()
