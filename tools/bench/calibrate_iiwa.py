#!/usr/bin/python3
"""Issue 11's measurement: hand-eye calibration of simulated IIWA scans, and reconstruction with it.

  /usr/bin/python3 tools/bench/calibrate_iiwa.py [--scans 3] [--frames 40] [--width 640 --height 480] [--out DIR]

Simulates SCANS wrist-camera scans (`keyshape simulate --robot iiwa14`: recorded hand-eye 5 mm / 1 degree off, 0.02
degree encoder noise), runs `keyshape calibrate` on them, and compares the estimate with truth/hand_eye.json. Then
reconstructs every scan from the recorded, the calibrated and the true calibration, with `--refine none` (the
kinematic poses as they are) and with ICP, and reports against truth/poses.txt each one's ATE (TUM's evaluate_ate:
RMSE after a rigid alignment, numpy here) and its absolute error (RMSE of positions in the robot's world frame, no
alignment: where a planner would put the object).
"""
import argparse, json, os, shutil, subprocess, sys, time
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
KEYSHAPE = os.path.join(ROOT, "build", "keyshape")


def run(*args):
    subprocess.run([KEYSHAPE, *args], check=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def matrix(path):
    return np.array(json.load(open(path))["T_flange_camera"], dtype=float)


def positions(path):
    rows = [line.split() for line in open(path) if line.strip() and not line.startswith("#")]
    return np.array([[float(v) for v in row[1:4]] for row in rows])


def ate(estimate, truth):
    """RMSE of positions after the rigid (Horn/Umeyama, no scale) alignment of estimate onto truth."""
    mu_e, mu_t = estimate.mean(0), truth.mean(0)
    U, _, Vt = np.linalg.svd((truth - mu_t).T @ (estimate - mu_e))
    S = np.diag([1, 1, np.sign(np.linalg.det(U @ Vt))])
    R = U @ S @ Vt
    aligned = (R @ (estimate - mu_e).T).T + mu_t
    return float(np.sqrt(((aligned - truth) ** 2).sum(1).mean()))


def absolute(estimate, truth):
    return float(np.sqrt(((estimate - truth) ** 2).sum(1).mean()))


def error(estimate, truth):
    E = np.linalg.inv(truth) @ estimate
    angle = np.degrees(np.arccos(np.clip((np.trace(E[:3, :3]) - 1) / 2, -1, 1)))
    return 1e3 * np.linalg.norm(estimate[:3, 3] - truth[:3, 3]), angle


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--scans", type=int, default=3)
    parser.add_argument("--frames", type=int, default=40)
    parser.add_argument("--width", type=int, default=640)
    parser.add_argument("--height", type=int, default=480)
    parser.add_argument("--seed", type=int, default=5)
    parser.add_argument("--out", default="/tmp/keyshape-calibrate-bench")
    a = parser.parse_args()
    shutil.rmtree(a.out, ignore_errors=True)
    run("simulate", "--robot", "iiwa14", "--scenes", str(a.scans), "--frames", str(a.frames), "--width", str(a.width),
        "--height", str(a.height), "--seed", str(a.seed), "--out", a.out)
    scans = sorted(os.path.join(a.out, d) for d in os.listdir(a.out))
    calibrated = os.path.join(a.out, "hand_eye_calibrated.json")
    start = time.time()
    run("calibrate", *scans, "--out", calibrated)
    seconds = time.time() - start
    truth = matrix(os.path.join(scans[0], "truth", "hand_eye.json"))
    recorded_path = os.path.join(a.out, "hand_eye_recorded.json")
    shutil.copy(os.path.join(scans[0], "hand_eye.json"), recorded_path)
    print(f"{a.scans} scans of {a.frames} frames at {a.width} x {a.height}; calibrate took {seconds:.0f} s")
    for name, path in (("recorded", recorded_path), ("calibrated", calibrated)):
        mm, deg = error(matrix(path), truth)
        print(f"  {name:10s} hand-eye: {mm:.2f} mm, {deg:.3f} deg from the true mount")
    true_path = os.path.join(a.out, "hand_eye_true.json")
    true_file = json.load(open(recorded_path))
    true_file["T_flange_camera"] = truth.tolist()
    json.dump(true_file, open(true_path, "w"))
    variants = (("recorded", recorded_path), ("calibrated", calibrated), ("true", true_path))
    results = {}  # (variant, refine) -> [(ate, absolute) per scan]
    for scan in scans:
        truth_positions = positions(os.path.join(scan, "truth", "poses.txt"))
        for name, path in variants:
            shutil.copy(path, os.path.join(scan, "hand_eye.json"))
            for refine in ("none", "icp"):
                run("reconstruct", scan, "--refine", refine)
                estimate = positions(os.path.join(scan, "recon", "poses_refined.txt"))
                results.setdefault((name, refine), []).append((ate(estimate, truth_positions),
                                                               absolute(estimate, truth_positions)))
        shutil.copy(recorded_path, os.path.join(scan, "hand_eye.json"))
    print("camera positions against the truth, mean over the scans, mm:")
    print("  %-10s %14s %14s %14s %14s" % ("hand-eye", "kinematic ATE", "kinematic abs", "ICP ATE", "ICP abs"))
    for name, _ in variants:
        row = []
        for refine in ("none", "icp"):
            values = np.array(results[(name, refine)]) * 1e3
            row += list(values.mean(0))
        print("  %-10s %14.3f %14.3f %14.3f %14.3f" % (name, *row))
    icp_ate = {name: np.mean([v[0] for v in results[(name, "icp")]]) for name, _ in variants}
    print("  ICP ATE calibrated / true: %.3f" % (icp_ate["calibrated"] / icp_ate["true"]))


if __name__ == "__main__":
    sys.exit(main())
