#!/usr/bin/env python3
"""The back-end against VO alone (issue 15): kinect_vo_offline --sequential on the development sequences with
--backend off and on, RANSAC seeds 1..--seeds, ATE and RPE of trajectory.txt (the corrected one with the
back-end), loops found / accepted / rejected, back-end CPU per keyframe and VO CPU per frame (without the
back-end's, which runs inline in --sequential). Reported as mean +- half the spread (max - min) over the seeds.

Usage (after sourcing the workspace):
    /usr/bin/python3 kinect_vo/scripts/benchmark_backend.py [--data DIR] [--seeds 5] [--config YAML|--preset NAME]
        [--sequences tum_fr1_rpy_a,7scenes_redkitchen_a] [--out DIR] [--json FILE]
"""
import argparse
import json
import os
import sys
import tempfile

try:
    from kinect_vo_tools import benchmarking
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "src"))
    from kinect_vo_tools import benchmarking

HERE = os.path.dirname(os.path.realpath(__file__))
DEFAULT_DATA = os.path.join(os.path.dirname(os.path.dirname(HERE)), "..", "shared", "data")
FIELDS = (("ate_m", "ATE [m]", 4), ("rpe_m_s", "RPE [m/s]", 4), ("rpe_deg_s", "RPE [deg/s]", 3),
          ("keyframes", "keyframes", 1), ("loops_found", "loops found", 1), ("loops_accepted", "accepted", 1),
          ("loops_rejected", "rejected", 1), ("backend_cpu_ms_per_keyframe", "BE CPU/kf [ms]", 2),
          ("vo_cpu_ms", "VO CPU/frame [ms]", 2))


def groundtruth_of(dataset):
    with open(os.path.join(dataset, "dataset.yaml")) as f:
        for line in f:
            if line.startswith("groundtruth:"):
                return os.path.join(dataset, line.split(":", 1)[1].split("#")[0].strip())
    return os.path.join(dataset, "groundtruth.txt")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--data", default=DEFAULT_DATA)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--sequences", default=",".join(benchmarking.SEQUENCES))
    ap.add_argument("--config", default="")
    ap.add_argument("--preset", default="")
    ap.add_argument("--out", default="")
    ap.add_argument("--json", default="")
    args = ap.parse_args()
    config_args = ["--config", args.config] if args.config else (["--preset", args.preset] if args.preset else [])
    root = args.out or tempfile.mkdtemp(prefix="kinect_vo_backend_")
    results = {}
    for sequence in args.sequences.split(","):
        dataset = os.path.join(args.data, sequence)
        for backend in ("off", "on"):
            rows = []
            for seed in range(1, args.seeds + 1):
                out = os.path.join(root, sequence, backend, str(seed))
                s = benchmarking.run_vo(dataset, out, [*config_args, "--backend", backend, "--sequential"], seed,
                                        extra_args=["--no-map"])
                ate, rpe_m, rpe_deg = benchmarking.evaluate(groundtruth_of(dataset), out)
                rows.append({"ate_m": ate, "rpe_m_s": rpe_m, "rpe_deg_s": rpe_deg,
                             "keyframes": s.get("backend_keyframes", 0), "loops_found": s.get("backend_loops_found", 0),
                             "loops_accepted": s.get("backend_loops_accepted", 0),
                             "loops_rejected": s.get("backend_loops_rejected", 0),
                             "backend_cpu_ms_per_keyframe": s.get("backend_cpu_ms_per_keyframe", 0.0),
                             "vo_cpu_ms": s.get("vo_cpu_ms_mean_without_backend", s.get("vo_cpu_ms_mean", 0.0))})
                print(f"{sequence} backend {backend} seed {seed}: " +
                      ", ".join(f"{k} {rows[-1][k]:.4g}" for k, _, _ in FIELDS), flush=True)
            results[f"{sequence}/{backend}"] = rows
    print("\n| sequence | back-end | " + " | ".join(label for _, label, _ in FIELDS) + " |")
    print("|---|---|" + "---|" * len(FIELDS))
    for key, rows in results.items():
        sequence, backend = key.split("/")
        cells = []
        for field, _, digits in FIELDS:
            mean, spread = benchmarking.mean_and_spread([r[field] for r in rows])
            cells.append(f"{mean:.{digits}f} +- {spread / 2:.{digits}f}")
        print(f"| {sequence} | {backend} | " + " | ".join(cells) + " |")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(results, f, indent=1)


if __name__ == "__main__":
    main()
