#!/usr/bin/env python3
"""Accuracy of kinect_vo's configurations beside the peers measured on the same frames, the local-model size
table (N = 1, 5, 10, 17 of 35) and the spread over RANSAC seeds.

Usage (after sourcing the workspace): /usr/bin/python3 kinect_vo/scripts/benchmark_accuracy.py
    [--data DIR] [--seeds 5] [--out DIR] [--skip-n-table]
Prints markdown tables and writes them (benchmark_accuracy.md) and every run (runs.csv) into --out.
"""
import argparse
import csv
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

# Targets and the peers' figures on these frames (issue 3): ATE RMSE [m], RPE [m/s], RPE [deg/s].
TARGETS = {"tum_fr1_rpy_a": (0.035, 0.045, 1.8), "7scenes_redkitchen_a": (0.039, 0.032, 1.43)}
BEST_PEERS = {
    "tum_fr1_rpy_a": ("0.035 RTAB-Map F2M+BA (lost frames)", "0.048 OpenCV RgbdICP", "1.99 OpenCV RgbdICP"),
    "7scenes_redkitchen_a": ("0.039 RTAB-Map F2M", "0.032 RTAB-Map F2F", "1.43 RTAB-Map F2M+BA"),
}
LITERAL = {"tum_fr1_rpy_a": (0.045, 0.077, 2.56), "7scenes_redkitchen_a": (0.076, 0.057, 1.92)}
N_TABLE = [("1 (frame to frame)", 1, 1), ("5", 5, 1), ("10", 10, 1), ("17 of 35", 17, 2)]


def measure(dataset, out_root, tag, config_args, seeds, extra=()):
    results = []
    for seed in range(1, seeds + 1):
        out = os.path.join(out_root, f"{os.path.basename(dataset)}_{tag}_seed{seed}")
        summary = benchmarking.run_vo(dataset, out, config_args, seed, True, extra)
        ate, rpe_t, rpe_r = benchmarking.evaluate(os.path.join(dataset, "groundtruth.txt"), out)
        results.append(dict(sequence=os.path.basename(dataset), tag=tag, seed=seed, ate_m=ate, rpe_m_s=rpe_t,
                            rpe_deg_s=rpe_r, frames=summary["frames_in"], poses=summary["poses_written"],
                            lost=summary["frames_lost"]))
        print(f"  {tag} {os.path.basename(dataset)} seed {seed}: ATE {ate:.4f} RPE {rpe_t:.4f} {rpe_r:.3f}",
              file=sys.stderr)
    return results


def summarise(rows):
    out = {}
    for key in ("ate_m", "rpe_m_s", "rpe_deg_s"):
        out[key] = benchmarking.mean_and_spread([r[key] for r in rows])
    out["lost"] = max(r["lost"] for r in rows)
    out["all_frames"] = all(r["poses"] == r["frames"] for r in rows)
    return out


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=os.path.normpath(DEFAULT_DATA))
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--out", default=None)
    parser.add_argument("--skip-n-table", action="store_true")
    args = parser.parse_args()
    out_root = args.out or tempfile.mkdtemp(prefix="kinect_vo_accuracy_")
    os.makedirs(out_root, exist_ok=True)

    all_rows, lines = [], []
    lines += ["## Accuracy against the targets (mean over %d RANSAC seeds, +- half the spread)" % args.seeds, "",
              "| sequence | configuration | ATE RMSE [m] | RPE [m/s] | RPE [deg/s] | every frame / lost | target | best peer | meets target |",
              "|---|---|---|---|---|---|---|---|---|"]
    variants = [("default", ["--preset", "default"], ()),
                ("thesis", ["--preset", "thesis"], ()),
                ("thesis, depth treated as registered", ["--preset", "thesis"], ("--registration", "off"))]
    for sequence in benchmarking.SEQUENCES:
        dataset = os.path.join(args.data, sequence)
        for tag, config_args, extra in variants:
            rows = measure(dataset, out_root, tag.split(",")[0] + ("_noreg" if extra else ""), config_args, args.seeds, extra)
            all_rows += rows
            s = summarise(rows)
            target = TARGETS[sequence]
            meets = [s[k][0] <= t for k, t in zip(("ate_m", "rpe_m_s", "rpe_deg_s"), target)]
            verdict = " / ".join("yes" if m else "no" for m in meets)
            lines.append(f"| {sequence} | {tag} | {s['ate_m'][0]:.4f} +- {s['ate_m'][1] / 2:.4f} | "
                         f"{s['rpe_m_s'][0]:.4f} +- {s['rpe_m_s'][1] / 2:.4f} | "
                         f"{s['rpe_deg_s'][0]:.3f} +- {s['rpe_deg_s'][1] / 2:.3f} | "
                         f"{'yes' if s['all_frames'] else 'NO'} / {s['lost']} | "
                         f"<= {target[0]} / {target[1]} / {target[2]} | {' / '.join(BEST_PEERS[sequence])} | {verdict} |")
        lit = LITERAL[sequence]
        lines.append(f"| {sequence} | literal method as measured for issue 3 | {lit[0]} | {lit[1]} | {lit[2]} | - | - | - | - |")

    if not args.skip_n_table:
        lines += ["", "## Local model size N (poses the model is drawn from; seed 1)", "",
                  "| sequence | configuration | N | ATE RMSE [m] | RPE [m/s] | RPE [deg/s] |", "|---|---|---|---|---|---|"]
        for sequence in benchmarking.SEQUENCES:
            dataset = os.path.join(args.data, sequence)
            for base in ("default", "thesis"):
                for label, frames, stride in N_TABLE:
                    tag = f"{base}_N{frames}x{stride}"
                    overrides = {"local_model": {"frames": frames, "stride": stride}}
                    if base == "default" and frames == 1:
                        overrides["local_model"]["keyframes"] = 0  # strictly frame to frame
                    config = benchmarking.write_config(os.path.join(out_root, tag + ".yaml"), base, overrides)
                    rows = measure(dataset, out_root, tag, ["--config", config], 1)
                    all_rows += rows
                    r = rows[0]
                    lines.append(f"| {sequence} | {base} | {label} | {r['ate_m']:.4f} | {r['rpe_m_s']:.4f} | "
                                 f"{r['rpe_deg_s']:.3f} |")

    with open(os.path.join(out_root, "runs.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(all_rows[0].keys()))
        writer.writeheader()
        writer.writerows(all_rows)
    text = "\n".join(lines)
    with open(os.path.join(out_root, "benchmark_accuracy.md"), "w") as f:
        f.write(text + "\n")
    print(text)
    print(f"\n(runs and tables in {out_root})")


if __name__ == "__main__":
    main()
