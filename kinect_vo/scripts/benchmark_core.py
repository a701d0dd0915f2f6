#!/usr/bin/env python3
"""Benchmark of the visual odometry core on the shared Kinect v1 sequences: accuracy per configuration (over
several RANSAC seeds), speed with frames preloaded and with decoding, and time per stage beside the thesis's.

Usage (after sourcing the workspace): /usr/bin/python3 kinect_vo/scripts/benchmark_core.py
    [--data DIR] [--seeds N] [--configs thesis,default] [--out DIR]
Prints markdown tables; writes them and a CSV of every run into --out (default: a temporary directory).
Timing figures depend on the machine's load: compare ratios measured in one run, not across runs.
"""
import argparse
import csv
import os
import statistics
import sys
import tempfile

try:
    from kinect_vo_tools import benchmarking
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "src"))
    from kinect_vo_tools import benchmarking

HERE = os.path.dirname(os.path.realpath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DATA = os.path.join(os.path.dirname(REPO), "shared", "data")
SEQUENCES = benchmarking.SEQUENCES

# What the literal method reaches on these frames (issue 2's reference): ATE [m], RPE [m/s], RPE [deg/s].
LITERAL_REFERENCE = {"tum_fr1_rpy_a": (0.045, 0.077, 2.56), "7scenes_redkitchen_a": (0.076, 0.057, 1.92)}
# METHOD.md's per-stage figures on the thesis's machine [ms].
THESIS_STAGE_MS = {"clahe": 7.0, "cloud": 8.0, "features": 4.4, "ransac": 0.13}
THESIS_STAGE23_MS = 34.0  # ORB 500 + CLAHE, thread 2 + thread 3


# Label -> (named configuration, depth registration). The literal method is measured as its reference was:
# with 7-Scenes' unregistered depth treated as registered.
CONFIGS = {"thesis": ("thesis", "off"), "default": ("default", "auto")}


def run_vo(dataset, out, label, seed, preload):
    preset, registration = CONFIGS[label]
    return benchmarking.run_vo(dataset, out, ["--preset", preset], seed, preload, ["--registration", registration])


def evaluate(dataset, out):
    return benchmarking.evaluate(os.path.join(dataset, "groundtruth.txt"), out)


def spread(values):
    return benchmarking.mean_and_spread(values)[1]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--configs", default="thesis,default")
    parser.add_argument("--out", default=None)
    args = parser.parse_args()
    out_root = args.out or tempfile.mkdtemp(prefix="kinect_vo_benchmark_")
    os.makedirs(out_root, exist_ok=True)
    configs = args.configs.split(",")

    rows = []
    for sequence in SEQUENCES:
        dataset = os.path.join(args.data, sequence)
        for config in configs:
            for seed in range(1, args.seeds + 1):
                out = os.path.join(out_root, f"{sequence}_{config}_seed{seed}")
                summary = run_vo(dataset, out, config, seed, preload=True)
                ate, rpe_t, rpe_r = evaluate(dataset, out)
                rows.append(dict(sequence=sequence, config=config, seed=seed, ate_m=ate, rpe_m_s=rpe_t,
                                 rpe_deg_s=rpe_r, frames=summary["frames_in"], poses=summary["poses_written"],
                                 lost=summary["frames_lost"], fps_preloaded=summary["fps"],
                                 **{"ms_" + k: v for k, v in summary["stage_ms_median"].items()},
                                 vo_ms_median=summary["vo_ms_median"], peak_rss_mb=summary["peak_rss_mb"]))
                print(f"  {sequence} {config} seed {seed}: ATE {ate:.4f} m, RPE {rpe_t:.4f} m/s {rpe_r:.3f} deg/s, "
                      f"{summary['fps']:.1f} fps", file=sys.stderr)
            # One run with decoding in the loop, for the cost of reading PNG/JPEG.
            decoded = run_vo(dataset, os.path.join(out_root, f"{sequence}_{config}_decode"), config, 1, preload=False)
            for r in rows:
                if r["sequence"] == sequence and r["config"] == config:
                    r["fps_with_decoding"] = decoded["fps_with_decoding"]
                    r["load_ms_median"] = decoded["load_ms_median"]

    with open(os.path.join(out_root, "runs.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        writer.writerows(rows)

    lines = ["## Accuracy (mean over seeds; spread = max - min)", "",
             "| sequence | config | ATE RMSE [m] | RPE [m/s] | RPE [deg/s] | ATE spread [m] | frames / poses / lost | literal reference | within 25 % |",
             "|---|---|---|---|---|---|---|---|---|"]
    for sequence in SEQUENCES:
        for config in configs:
            rs = [r for r in rows if r["sequence"] == sequence and r["config"] == config]
            ate = statistics.mean(r["ate_m"] for r in rs)
            rpe_t = statistics.mean(r["rpe_m_s"] for r in rs)
            rpe_r = statistics.mean(r["rpe_deg_s"] for r in rs)
            ref = LITERAL_REFERENCE[sequence]
            within = all(abs(v - w) <= 0.25 * w for v, w in zip((ate, rpe_t, rpe_r), ref))
            lines.append(f"| {sequence} | {config} | {ate:.4f} | {rpe_t:.4f} | {rpe_r:.3f} | "
                         f"{spread([r['ate_m'] for r in rs]):.4f} | {rs[0]['frames']} / {rs[0]['poses']} / "
                         f"{max(r['lost'] for r in rs)} | {ref[0]} / {ref[1]} / {ref[2]} | "
                         f"{'yes' if within else 'no'} |")
    lines += ["", "## Speed (median over seeds; ORB 500, CLAHE on)", "",
              "| sequence | config | VO fps, preloaded | fps with decoding | decode ms | VO ms median | peak RSS [MB] |",
              "|---|---|---|---|---|---|---|"]
    for sequence in SEQUENCES:
        for config in configs:
            rs = [r for r in rows if r["sequence"] == sequence and r["config"] == config]
            lines.append(f"| {sequence} | {config} | {statistics.median(r['fps_preloaded'] for r in rs):.1f} | "
                         f"{rs[0]['fps_with_decoding']:.1f} | {rs[0]['load_ms_median']:.1f} | "
                         f"{statistics.median(r['vo_ms_median'] for r in rs):.2f} | "
                         f"{max(r['peak_rss_mb'] for r in rs):.0f} |")
    stages = ["mask", "clahe", "cloud", "features", "local_model", "match", "ransac", "integrate"]
    lines += ["", "## Per-stage median [ms] beside the thesis's figures", "",
              "| sequence | config | " + " | ".join(stages) + " | stage 2+3 total |", "|---|---|" + "---|" * (len(stages) + 1)]
    for sequence in SEQUENCES:
        for config in configs:
            rs = [r for r in rows if r["sequence"] == sequence and r["config"] == config]
            med = {s: statistics.median(r["ms_" + s] for r in rs) for s in stages}
            lines.append(f"| {sequence} | {config} | " + " | ".join(f"{med[s]:.2f}" for s in stages) +
                         f" | {sum(med.values()):.1f} |")
    lines.append("| thesis (METHOD.md) | ORB 500 + CLAHE | - | " +
                 " | ".join(str(THESIS_STAGE_MS.get(s, "-")) for s in stages[1:]) + f" | {THESIS_STAGE23_MS} |")
    text = "\n".join(lines)
    with open(os.path.join(out_root, "benchmark.md"), "w") as f:
        f.write(text + "\n")
    print(text)
    print(f"\n(runs and tables in {out_root})")


if __name__ == "__main__":
    main()
