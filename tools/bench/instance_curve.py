#!/usr/bin/env python3
"""Completion against the truth as a function of the number of training instances, at an equal number of samples.

  tools/bench/instance_curve.py --keyshape build/keyshape --work DIR [--scenes 200] [--frames 16]
                                [--instances 20,40,80,all] [--samples 320] [--val-per-scan 2] [--epochs 12]

Simulates `--scenes` mugs (640x480, `--frames` views each, 5 mm / 1 degree arm error, seed 7) into DIR/scans and
builds DIR/full from them, once. Then, for each count N of `--instances`, writes DIR/ds_N: the first N train
instances of DIR/full (sorted by name) with `--samples` / N samples each, evenly spaced over the scan's frames (as
many as the scan has, if fewer), `--val-per-scan` samples of each val scan, and the whole test split, so every model
is scored on the same never-seen mugs. Trains each for `--epochs` with the defaults, exports it, and scores it with
`keyshape eval --scans DIR/scans` against the simulator's truth. Prints one row per N: the completer against the
truth and against the labels, and the labels row (the training target) against the truth.

Every step leaves its output and is skipped when that output is there, so a rerun after an interruption goes on
where it stopped. The sample files are rewritten with numpy (`np.savez_compressed`), which keyshape reads like its
own. Needs Debian's python3-numpy.
"""
import argparse
import json
import os
import subprocess
import sys
import time
import zlib

import numpy as np


def run(command, log):
    """Runs a keyshape step, its output into `log`; exits with its log's tail when it fails. Returns the seconds."""
    start = time.time()
    with open(log, "w") as out:
        code = subprocess.call(command, stdout=out, stderr=subprocess.STDOUT)
    if code != 0:
        sys.stderr.write(open(log).read()[-2000:])
        raise SystemExit(f"{' '.join(command)} failed ({code}); see {log}")
    return time.time() - start


def write_subset(full, out, instances, per_instance, per_val_scan):
    """DS `out` from DS `full`: the first `instances` train instances with `per_instance` samples each."""
    index = json.load(open(os.path.join(full, "dataset.json")))
    train = sorted({f["instance"] for f in index["files"] if f["split"] == "train"})[:instances]
    os.makedirs(os.path.join(out, "samples"), exist_ok=True)
    files = []
    for entry in index["files"]:
        keep = {"train": per_instance if entry["instance"] in train else 0, "val": per_val_scan, "test": None}
        keep = keep[entry["split"]]
        if keep == 0:
            continue
        arrays = np.load(os.path.join(full, entry["path"]))
        count = arrays["frame"].shape[0]
        pick = np.arange(count) if keep is None or keep >= count else np.round(np.linspace(0, count - 1, keep))
        pick = pick.astype(int)
        path = os.path.join(out, entry["path"])
        np.savez_compressed(path, **{name: arrays[name][pick] for name in arrays.files})
        crc = format(zlib.crc32(open(path, "rb").read()), "08x")
        files.append(dict(entry, samples=int(len(pick)), crc32=crc))
    index["files"] = files
    index["samples"] = sum(f["samples"] for f in files)
    index["splits"] = {s: sorted({f["instance"] for f in files if f["split"] == s}) for s in ("train", "val", "test")}
    with open(os.path.join(out, "dataset.json.tmp"), "w") as f:
        json.dump(index, f, indent=1)
    os.replace(os.path.join(out, "dataset.json.tmp"), os.path.join(out, "dataset.json"))
    return len(train), sum(f["samples"] for f in files if f["split"] == "train")


def scores(metrics_path):
    metrics = json.load(open(metrics_path))
    if not metrics.get("against_truth"):
        raise SystemExit(f"{metrics_path}: not scored against the truth (the scans have no truth/)")
    methods = {m["method"]: m for m in metrics["methods"]}
    return metrics, methods


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--keyshape", default="build/keyshape")
    parser.add_argument("--work", required=True)
    parser.add_argument("--scenes", type=int, default=200)
    parser.add_argument("--frames", type=int, default=16)
    parser.add_argument("--instances", default="20,40,80,all")
    parser.add_argument("--samples", type=int, default=320)
    parser.add_argument("--val-per-scan", type=int, default=2)
    parser.add_argument("--epochs", type=int, default=12)
    args = parser.parse_args()
    keyshape = os.path.abspath(args.keyshape)
    work = os.path.abspath(args.work)
    os.makedirs(work, exist_ok=True)
    scans, full = os.path.join(work, "scans"), os.path.join(work, "full")
    if not os.path.isfile(os.path.join(scans, "done")):
        seconds = run([keyshape, "simulate", "--category", "mug", "--scenes", str(args.scenes), "--frames",
                       str(args.frames), "--width", "640", "--height", "480", "--pose-noise-mm", "5",
                       "--pose-noise-deg", "1", "--seed", "7", "--out", scans], os.path.join(work, "simulate.log"))
        open(os.path.join(scans, "done"), "w").write(f"{seconds:.0f} s\n")
    if not os.path.isfile(os.path.join(work, "full.done")):
        seconds = run([keyshape, "dataset", "build", "--scans", scans, "--out", full], os.path.join(work, "build.log"))
        open(os.path.join(work, "full.done"), "w").write(f"{seconds:.0f} s\n")
    index = json.load(open(os.path.join(full, "dataset.json")))
    available = len({f["instance"] for f in index["files"] if f["split"] == "train"})
    print(f"{full}: {index['samples']} samples, {available} train instances, "
          f"{len(index['splits']['val'])} val, {len(index['splits']['test'])} test, {len(index['failed'])} failed")
    rows = []
    for word in args.instances.split(","):
        n = available if word == "all" else int(word)
        if n > available:
            raise SystemExit(f"--instances {n}: the dataset has only {available} train instances")
        ds, out = os.path.join(work, f"ds_{n}"), os.path.join(work, f"run_{n}")
        model, metrics_path = os.path.join(work, f"model_{n}.pt"), os.path.join(work, f"metrics_{n}.json")
        if not os.path.isfile(os.path.join(ds, "dataset.json")):
            write_subset(full, ds, n, max(1, args.samples // n), args.val_per_scan)
        train_s = None
        if not os.path.isfile(os.path.join(out, "best", "model.pt")):
            train_s = run([keyshape, "train", "--dataset", ds, "--out", out, "--epochs", str(args.epochs)],
                          os.path.join(work, f"train_{n}.log"))
        if not os.path.isfile(model):
            run([keyshape, "export", out, "--out", model], os.path.join(work, f"export_{n}.log"))
        if not os.path.isfile(metrics_path):
            run([keyshape, "eval", "--model", model, "--dataset", ds, "--split", "test", "--scans", scans, "--out",
                 metrics_path], os.path.join(work, f"eval_{n}.log"))
        metrics, methods = scores(metrics_path)
        train_samples = sum(f["samples"] for f in json.load(open(os.path.join(ds, "dataset.json")))["files"]
                            if f["split"] == "train")
        rows.append((n, train_samples, train_s, metrics, methods))
    names = " / ".join(rows[0][3]["keypoint_names"]) if rows else ""
    print(f"| train instances | train samples | train s | against | F@5mm | Chamfer mm | IoU | {names} mm | "
          "safety FN | FP |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for n, samples, train_s, metrics, methods in rows:
        completer = methods["shape completion (keyshape)"]
        for reference, name, method in (("truth", "truth", completer), ("label", "labels", completer),
                                        ("truth", "truth (labels row)", methods.get("labels (the training target)"))):
            if method is None or method.get(reference) is None:
                continue
            s = method[reference]
            errors = [s["keypoint_mm"].get(name) for name in metrics["keypoint_names"]]
            keypoints = " / ".join("-" if v is None else f"{v:.1f}" for v in errors)
            safety = method.get("safety") or {}
            fn = fp = ""
            if reference == "truth" and method is completer and safety:
                fn = f"{safety['false_negative_rate'] * 100:.0f} % ({safety['false_negatives']}/" \
                     f"{safety['true_collisions']})"
                fp = f"{safety['false_positive_rate'] * 100:.0f} %"
            iou = "-" if s["iou"] is None else f"{s['iou']:.3f}"
            seconds = "" if train_s is None or method is not completer or reference != "truth" else f"{train_s:.0f}"
            print(f"| {n} | {samples} | {seconds} | {name} | {s['fscore_5mm']:.3f} | {s['chamfer_mm']:.2f} | {iou} | "
                  f"{keypoints} | {fn} | {fp} |")


if __name__ == "__main__":
    main()
