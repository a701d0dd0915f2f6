#!/usr/bin/env python3
"""Fold table (issue 17): kinect_vo's configurations and OpenCV's dense odometry on the four folds, the two
halves of each development sequence, with leave-one-fold-out scoring of candidate choices.

A fold is a temporary dataset directory: dataset.yaml, the ground truth and the image folders symlinked from
the sequence, and an associations.txt cut to the fold's frames (written under --out or a temp dir, never
beside the data). Where depth is not registered to colour, the mapping every run would estimate from the fold's
frames is estimated once and written into a copy of the fold's dataset.yaml. kinect_vo runs with --sequential
(deterministic for a seed); each kinect_vo configuration is run with RANSAC seeds 1..--seeds and reported as
mean +- half the spread (max - min). The OpenCV peers
(RgbdOdometry, RgbdICPOdometry, via kinect_vo_rgbd_odometry_bench) are deterministic and run once.

Usage (after sourcing the workspace):
    /usr/bin/python3 kinect_vo/scripts/benchmark_folds.py [--data DIR] [--configs default,thesis,rgbd,rgbd_icp]
        [--seeds 3] [--frames-limit N] [--candidates A.yaml,B.yaml,...] [--baseline default] [--json FILE]
        [--out DIR] [--jobs N] [--reuse]
--configs: preset names (default, thesis), config YAML paths, and the peers rgbd / rgbd_icp.
--candidates: presets or YAMLs; each is run on every fold, and for each fold the candidate that scores best on
the other three (mean ratio of the three metrics to --baseline's) is reported on the held-out fold, beside the
protocol's check (helps, or stays within the seed spread, on every fold and metric).
"""
import argparse
import concurrent.futures
import json
import os
import statistics
import sys
import tempfile

try:
    from kinect_vo_tools import benchmarking, trajectory_metrics
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "src"))
    from kinect_vo_tools import benchmarking, trajectory_metrics

HERE = os.path.dirname(os.path.realpath(__file__))
DEFAULT_DATA = os.path.join(os.path.dirname(os.path.dirname(HERE)), "..", "shared", "data")

# (sequence, first frame, one past the last frame): the two halves of each development sequence.
FOLDS = [("tum_fr1_rpy_a", 0, 100), ("tum_fr1_rpy_a", 100, 200),
         ("7scenes_redkitchen_a", 0, 250), ("7scenes_redkitchen_a", 250, 500)]
PEERS = {"rgbd": "RgbdOdometry", "rgbd_icp": "RgbdICPOdometry"}
METRICS = (("ate_m", "ATE RMSE [m]", 4), ("rpe_m_s", "RPE [m/s]", 4), ("rpe_deg_s", "RPE [deg/s]", 3))


def fold_name(fold):
    sequence, first, end = fold
    return f"{sequence}:{first}-{end - 1}"


def make_fold(data, fold, root):
    """Writes the fold's dataset directory under root; returns its path."""
    sequence, first, end = fold
    source = os.path.abspath(os.path.join(data, sequence))
    target = os.path.join(root, "folds", f"{sequence}_{first}-{end - 1}")
    os.makedirs(target, exist_ok=True)
    with open(os.path.join(source, "associations.txt")) as f:
        lines = f.read().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    frames = [line for line in lines if line.strip() and not line.startswith("#")]
    if len(frames) < end:
        sys.exit(f"{sequence} has {len(frames)} frames, fold {fold_name(fold)} needs {end}")
    with open(os.path.join(target, "associations.txt"), "w") as f:
        f.write("\n".join(comments + frames[first:end]) + "\n")
    # Everything else the readers open (dataset.yaml, the ground truth it names, the image folders) is linked.
    for entry in os.listdir(source):
        if entry == "associations.txt" or (entry == "dataset.yaml" and os.path.exists(os.path.join(target, entry))):
            continue
        link = os.path.join(target, entry)
        if not os.path.lexists(link):
            os.symlink(os.path.join(source, entry), link)
    return target


def cache_registration(fold_dir, out_root):
    """Estimates the depth-to-colour mapping of an unregistered fold once (as every run would, from the same
    frames of the fold) and writes it into the fold's dataset.yaml as depth_to_rgb, so that the runs skip the
    estimate (the slow part of opening such a sequence). The mapping lies on the estimator's grid (0.0025 in
    scale, 0.5 px in shift), so the four decimals the runner prints carry it (to float rounding)."""
    link = os.path.join(fold_dir, "dataset.yaml")
    with open(link) as f:
        text = f.read()
    if not os.path.islink(link) or "depth_to_rgb:" in text:
        return
    out = os.path.join(out_root, "runs", "registration_" + os.path.basename(fold_dir))
    summary = benchmarking.run_runner(fold_dir, out, ["--frames", "1", "--no-map", "--sequential"])
    mapping = summary.get("depth_to_rgb", {})
    if not mapping.get("applied"):
        return  # registered already, or no estimate: every run does the same
    os.unlink(link)
    with open(link, "w") as f:
        f.write(text.rstrip("\n") + "\n# estimated once for this fold by benchmark_folds.py (" +
                summary["depth_registration"] + ")\n" +
                f"depth_to_rgb: {{scale: {mapping['scale']}, shift_u: {mapping['shift_u']}, "
                f"shift_v: {mapping['shift_v']}}}\n")


def groundtruth_path(fold_dir):
    name = "groundtruth.txt"
    with open(os.path.join(fold_dir, "dataset.yaml")) as f:
        for line in f:
            if line.startswith("groundtruth:"):
                name = line.split(":", 1)[1].split("#")[0].strip()
    return os.path.join(fold_dir, name)


def evaluate(groundtruth, trajectory):
    """ATE RMSE [m], RPE per second translation [m/s] and rotation [deg/s], as kinect_vo_evaluate reports them."""
    quiet = lambda message: None  # noqa: E731 (comment lines and the like are not news here)
    gt = trajectory_metrics.load_tum_trajectory(groundtruth, warn=quiet)
    est = trajectory_metrics.load_tum_trajectory(trajectory, warn=quiet)
    ev = trajectory_metrics.evaluate_trajectories(gt, est)
    rpe = ev.rpe_per_second
    return dict(ate_m=ev.ate["rmse"], rpe_m_s=trajectory_metrics.summary_statistics(rpe.translation_errors_m)["rmse"],
                rpe_deg_s=trajectory_metrics.summary_statistics(rpe.rotation_errors_deg)["rmse"],
                poses=int(ev.associated_count))


def config_args(config):
    if config in ("default", "thesis"):
        return ["--preset", config]
    if not os.path.isfile(config):
        sys.exit(f"--configs/--candidates: '{config}' is neither a preset, a peer nor a config file")
    return ["--config", os.path.abspath(config)]


def label(config):
    if config in PEERS:
        return PEERS[config]
    return os.path.splitext(os.path.basename(config))[0] if os.path.isfile(config) else config


def run_one(job):
    """One run: (config, fold index, seed or None, fold dir, out root) -> row dict."""
    config, index, seed, fold_dir, out_root, reuse = job
    tag = f"{label(config)}_fold{index}" + (f"_seed{seed}" if seed is not None else "")
    out = os.path.join(out_root, "runs", tag)
    done = all(os.path.exists(os.path.join(out, name)) for name in ("summary.json", "trajectory.txt"))
    if reuse and done:
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        frames, lost = ((summary["frames"] + 1, summary["failures"]) if config in PEERS else
                        (summary["frames_in"], summary["frames_lost"]))
    elif config in PEERS:
        import subprocess
        subprocess.run([benchmarking.tool("kinect_vo_rgbd_odometry_bench"), "--dataset", fold_dir, "--out", out,
                        "--method", config, "--threads", "1"], check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        frames, lost = summary["frames"] + 1, summary["failures"]
    else:
        summary = benchmarking.run_runner(fold_dir, out, [*config_args(config), "--seed", str(seed),
                                                          "--sequential", "--preload", "--no-map"])
        frames, lost = summary["frames_in"], summary["frames_lost"]
    row = dict(config=label(config), fold=fold_name(FOLDS[index]), fold_index=index, seed=seed, frames=frames,
               lost=lost, **evaluate(groundtruth_path(fold_dir), os.path.join(out, "trajectory.txt")))
    print(f"  {row['config']} {row['fold']} seed {seed}: ATE {row['ate_m']:.4f} RPE {row['rpe_m_s']:.4f} "
          f"{row['rpe_deg_s']:.3f}", file=sys.stderr)
    return row


def summarise(rows):
    """Mean and spread (max - min) of each metric over the seeds of one (config, fold)."""
    out = {key: benchmarking.mean_and_spread([r[key] for r in rows]) for key, _, _ in METRICS}
    out["lost"] = max(r["lost"] for r in rows)
    out["seeds"] = len(rows)
    return out


def table(labels, summaries, title):
    lines = [f"## {title}", "", "| fold | configuration | " + " | ".join(h for _, h, _ in METRICS) + " | lost |",
             "|---|---|" + "---|" * len(METRICS) + "---|"]
    for index, fold in enumerate(FOLDS):
        for name in labels:
            s = summaries.get((name, index))
            if s is None:
                continue
            cells = []
            for key, _, digits in METRICS:
                mean, spread = s[key]
                cells.append(f"{mean:.{digits}f}" + (f" +- {spread / 2:.{digits}f}" if s["seeds"] > 1 else ""))
            lines.append(f"| {fold_name(fold)} | {name} | " + " | ".join(cells) + f" | {s['lost']} |")
    return lines


def ratio_score(summaries, candidate, baseline, folds):
    """Mean over folds and metrics of candidate / baseline (below 1 is better)."""
    ratios = [summaries[(candidate, i)][key][0] / summaries[(baseline, i)][key][0]
              for i in folds for key, _, _ in METRICS if summaries[(baseline, i)][key][0] > 0]
    return statistics.mean(ratios) if ratios else float("inf")


def protocol_check(summaries, candidate, baseline, index):
    """Per metric: 'helps', 'within spread' or 'worse' against the baseline on one fold."""
    verdicts = []
    c, b = summaries[(candidate, index)], summaries[(baseline, index)]
    for key, _, _ in METRICS:
        delta = c[key][0] - b[key][0]
        tolerance = max(c[key][1], b[key][1])  # the larger seed spread of the two
        verdicts.append("helps" if delta < 0 else "within spread" if delta <= tolerance else "worse")
    return verdicts


def leave_one_out(labels, summaries, baseline):
    lines = ["", f"## Leave-one-fold-out choice among {', '.join(labels)} (score: mean ratio of the three metrics "
                 f"to {baseline} on the three other folds)", "",
             "| held-out fold | chosen | score on the other three | held-out ratio to baseline | "
             + " | ".join(h for _, h, _ in METRICS) + " |",
             "|---|---|---|---|" + "---|" * len(METRICS)]
    choices = []
    for held_out in range(len(FOLDS)):
        others = [i for i in range(len(FOLDS)) if i != held_out]
        scored = sorted((ratio_score(summaries, name, baseline, others), name) for name in labels)
        score, chosen = scored[0]
        s = summaries[(chosen, held_out)]
        cells = [f"{s[key][0]:.{digits}f}" for key, _, digits in METRICS]
        lines.append(f"| {fold_name(FOLDS[held_out])} | {chosen} | {score:.3f} | "
                     f"{ratio_score(summaries, chosen, baseline, [held_out]):.3f} | " + " | ".join(cells) + " |")
        choices.append(dict(held_out=fold_name(FOLDS[held_out]), chosen=chosen, score_others=score,
                            ratio_held_out=ratio_score(summaries, chosen, baseline, [held_out])))
    lines += ["", f"## Protocol check against {baseline} (helps / within spread / worse, per metric: "
                  + ", ".join(h for _, h, _ in METRICS) + ")", "",
              "| candidate | " + " | ".join(fold_name(f) for f in FOLDS) + " | every fold |",
              "|---|" + "---|" * len(FOLDS) + "---|"]
    checks = {}
    for name in labels:
        if name == baseline:
            continue
        per_fold = [protocol_check(summaries, name, baseline, i) for i in range(len(FOLDS))]
        passes = all(v != "worse" for fold in per_fold for v in fold)
        checks[name] = dict(per_fold=per_fold, passes=passes)
        lines.append(f"| {name} | " + " | ".join(" / ".join(v) for v in per_fold) +
                     f" | {'passes' if passes else 'fails'} |")
    return lines, choices, checks


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=os.path.normpath(DEFAULT_DATA))
    parser.add_argument("--configs", default="default,thesis,rgbd,rgbd_icp",
                        help="comma-separated presets, config YAMLs and peers (rgbd, rgbd_icp)")
    parser.add_argument("--seeds", type=int, default=3, help="RANSAC seeds 1..N per kinect_vo configuration")
    parser.add_argument("--frames-limit", type=int, default=0, help="at most N frames of each fold (quick run)")
    parser.add_argument("--candidates", default="", help="comma-separated presets or YAMLs for leave-one-fold-out")
    parser.add_argument("--baseline", default="default", help="reference of the ratios and the protocol check")
    parser.add_argument("--json", default=None, help="write every run and summary here")
    parser.add_argument("--out", default=None, help="fold directories and runs (default: a new temp dir)")
    parser.add_argument("--estimate-registration-every-run", action="store_true",
                        help="do not estimate an unregistered fold's depth-to-colour mapping once for all its runs")
    parser.add_argument("--reuse", action="store_true",
                        help="take runs already in --out (same configuration name, fold and seed) instead of "
                             "running them again: only while neither the binaries nor those configurations changed")
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (results do not depend on it)")
    args = parser.parse_args()
    if args.seeds < 1 or args.frames_limit < 0 or args.jobs < 1:
        parser.error("--seeds and --jobs >= 1, --frames-limit >= 0")
    out_root = os.path.abspath(args.out or tempfile.mkdtemp(prefix="kinect_vo_folds_"))
    data = os.path.abspath(args.data)
    if os.path.commonpath([out_root, data]) == data:
        parser.error("--out must not lie inside --data")
    os.makedirs(out_root, exist_ok=True)
    if args.frames_limit:  # the first frames of each fold
        FOLDS[:] = [(sequence, first, min(end, first + args.frames_limit)) for sequence, first, end in FOLDS]
    fold_dirs = [make_fold(data, fold, out_root) for fold in FOLDS]
    if not args.estimate_registration_every_run:
        for fold_dir in fold_dirs:
            cache_registration(fold_dir, out_root)

    configs = [c for c in args.configs.split(",") if c]
    candidates = [c for c in args.candidates.split(",") if c]
    if candidates and args.baseline not in candidates:
        candidates.insert(0, args.baseline)
    wanted = list(dict.fromkeys(configs + candidates))
    jobs = []
    for config in wanted:
        if config not in PEERS:
            config_args(config)  # fail early on a bad name
        for index, fold_dir in enumerate(fold_dirs):
            for seed in ([None] if config in PEERS else range(1, args.seeds + 1)):
                jobs.append((config, index, seed, fold_dir, out_root, args.reuse))
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        rows = list(pool.map(run_one, jobs))

    summaries = {}
    for config in wanted:
        for index in range(len(FOLDS)):
            mine = [r for r in rows if r["config"] == label(config) and r["fold_index"] == index]
            summaries[(label(config), index)] = summarise(mine)

    limit = f", first {args.frames_limit} frames of each fold" if args.frames_limit else ""
    lines = table([label(c) for c in configs], summaries,
                  f"Fold table (kinect_vo: mean +- half the spread of {args.seeds} RANSAC seeds{limit})")
    choices, checks = [], {}
    if candidates:
        extra = [label(c) for c in candidates if c not in configs]
        if extra:
            lines += [""] + table(extra, summaries, "Candidates")
        more, choices, checks = leave_one_out([label(c) for c in candidates], summaries, label(args.baseline))
        lines += more
    text = "\n".join(lines)
    print(text)
    print(f"\n(folds and runs in {out_root})")
    if args.json:
        with open(args.json, "w") as f:
            json.dump(dict(folds=[fold_name(f) for f in FOLDS], frames_limit=args.frames_limit, seeds=args.seeds,
                           runs=rows,
                           summaries=[dict(config=name, fold=fold_name(FOLDS[i]),
                                           **{k: list(v) if isinstance(v, tuple) else v for k, v in s.items()})
                                      for (name, i), s in summaries.items()],
                           leave_one_out=choices, protocol=checks), f, indent=1)


if __name__ == "__main__":
    main()
