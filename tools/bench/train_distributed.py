#!/usr/bin/python3
"""Issue 12's measurement: data-parallel `keyshape train` on loopback against one process with the same global batch.

  /usr/bin/python3 tools/bench/train_distributed.py [--ranks 1,2] [--epochs 4] [--files 24] [--samples 24]
                                                    [--resolution 32] [--batch-size 8] [--out DIR]

Writes the analytic dataset (build/bench/synthetic_dataset: cylinders with handles, R^3 grids), then trains the
default network on it once per rank count, every run with the same flags and seed: one process with every core,
or N processes (RANK/WORLD_SIZE/MASTER_* as torchrun sets them) with cores/N threads each. Reports the train and
validation curves side by side (the largest difference in train loss, relative, and in val IoU) and throughput in
training samples per second: train samples x epochs / the run's wall time (start-up and validation included).
"""
import argparse, csv, os, shutil, socket, subprocess, sys, time

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
BUILD = os.path.join(ROOT, "build")


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def metrics(run):
    with open(os.path.join(run, "metrics.csv")) as f:
        return list(csv.DictReader(f))


def train(dataset, run, ranks, threads, args):
    flags = [os.path.join(BUILD, "keyshape"), "train", "--dataset", dataset, "--out", run, "--epochs", str(args.epochs),
             "--batch-size", str(args.batch_size), "--seed", "3", "--threads", str(threads)]
    port = free_port()
    start = time.time()
    procs = []
    for rank in range(ranks):
        env = dict(os.environ)
        if ranks > 1:
            env.update(RANK=str(rank), WORLD_SIZE=str(ranks), LOCAL_RANK=str(rank), LOCAL_WORLD_SIZE=str(ranks),
                       MASTER_ADDR="127.0.0.1", MASTER_PORT=str(port))
        procs.append(subprocess.Popen(flags, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True))
    outputs = [p.communicate()[0] for p in procs]
    seconds = time.time() - start
    for p, out in zip(procs, outputs):
        if p.returncode != 0:
            sys.exit(f"{ranks} ranks: a rank exited {p.returncode}:\n{out}")
    return seconds


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ranks", default="1,2")
    parser.add_argument("--epochs", type=int, default=4)
    parser.add_argument("--files", type=int, default=24)
    parser.add_argument("--samples", type=int, default=24)
    parser.add_argument("--resolution", type=int, default=32)
    parser.add_argument("--batch-size", type=int, default=8)
    parser.add_argument("--out", default="/tmp/keyshape-bench-train-distributed")
    parser.add_argument("--noise-floor", action="store_true",
                        help="also one rank with one thread: how far float rounding alone (another summation order "
                             "inside LibTorch's kernels) moves the curves")
    args = parser.parse_args()
    shutil.rmtree(args.out, ignore_errors=True)
    dataset = os.path.join(args.out, "ds")
    subprocess.run([os.path.join(BUILD, "bench", "synthetic_dataset"), dataset, "--resolution", str(args.resolution),
                    "--files", str(args.files), "--samples", str(args.samples), "--handles"], check=True)
    import json
    info = json.load(open(os.path.join(dataset, "dataset.json")))
    train_samples = sum(f["samples"] for f in info["files"] if f["split"] == "train")
    batches = train_samples // args.batch_size
    print(f"dataset: {train_samples} train samples at R={args.resolution}, batch {args.batch_size} "
          f"({batches} steps an epoch), {args.epochs} epochs, {os.cpu_count()} cores")
    plan = [(int(r), max(1, os.cpu_count() // int(r))) for r in args.ranks.split(",")]
    if args.noise_floor:
        plan.append((1, 1))
    runs = {}
    for ranks, threads in plan:
        label = f"{ranks} rank(s) x {threads} thread(s)"
        run = os.path.join(args.out, f"run{ranks}x{threads}")
        seconds = train(dataset, run, ranks, threads, args)
        runs[label] = (metrics(run), seconds)
        print(f"{label}: {seconds:.1f} s, {batches * args.batch_size * args.epochs / seconds:.2f} samples/s")
    labels = list(runs)
    base, base_seconds = runs[labels[0]]
    print("epoch  " + "  ".join(f"train loss / val IoU ({label})" for label in labels))
    for e in range(len(base)):
        print(f"{e + 1:5d}  " + "  ".join(f"{float(m[e]['train_loss']):.6f} / {float(m[e]['val_iou']):.4f}"
                                          for m, _ in runs.values()))
    for label in labels[1:]:
        m, seconds = runs[label]
        loss = max(abs(float(a["train_loss"]) - float(b["train_loss"])) / float(a["train_loss"]) for a, b in zip(base, m))
        iou = max(abs(float(a["val_iou"]) - float(b["val_iou"])) for a, b in zip(base, m))
        final = abs(float(base[-1]["val_iou"]) - float(m[-1]["val_iou"]))
        print(f"{label} against {labels[0]}: train loss within {loss:.2e} (relative), val IoU within {iou:.4f} "
              f"(final {final:.4f}); throughput x{base_seconds / seconds:.2f}")

if __name__ == "__main__":
    main()
