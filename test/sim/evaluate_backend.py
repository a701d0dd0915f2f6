#!/usr/bin/env python3
"""Evaluates the back-end on revisit cases: VO alone (--backend off) against the back-end (--backend on).

    evaluate_backend.py CASE [CASE ...] --out DIR [--backend off,on] [--preset NAME | --config YAML]
                        [--urdf FILE] [--seed N] [--min-gap S] [--keep]

A CASE is a TUM directory with groundtruth.txt (a rendered scenario, render_scenario.py, or a real sequence),
optionally followed by @N to play it N times (kinect_vo_offline --loops N: a looped sequence, where the second
pass revisits every place of the first). Each case is run with `kinect_vo_offline --sequential` once per back-end
setting, and for each run the script reports:

- ATE (RMSE after SE(3) alignment) and RPE per second, of trajectory.txt (with the back-end: the corrected
  trajectory) and, when written, of trajectory_vo.txt (the raw odometry of the same run);
- the end-point error: the motion from the first to the last pose against the true one (both anchored at their
  first pose, no alignment: docs/simulation.md's end error); on a circuit that ends where it started this is
  how far from its start the estimate ends;
- loops (loops.csv of the back-end: query_id, candidate_id, query_stamp, candidate_stamp, by_appearance, by_pose,
  score, outcome, reason, inliers, verify_ms): candidates found, accepted, false (accepted, but the two keyframes
  do not see the same place by the ground truth, loop_labels.py's rule), recall (the keyframes that revisit an
  earlier place, labelled from keyframes.txt and the ground truth, with an accepted true loop) and precision
  (accepted loops that are true); time per loop query (the verify_ms of a query's candidates summed) and per
  optimisation (the back-end's summary.json entries, when it writes them);
- CPU per frame (user + system time of the whole run over the frames read) and peak resident memory.

Writes DIR/report.md (tables), DIR/results.json and DIR/runs/<case>/<backend>/ (the runner's outputs; removed
after the evaluation unless --keep, except summary.json, loops.csv and keyframes.txt). Needs kinect_vo_offline on
PATH (source .ws/devel/setup.bash). A runner without --backend (before the back-end landed) runs VO alone only.
"""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import time
from typing import Dict, List, Optional

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import loop_labels  # noqa: E402

REPO_ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(REPO_ROOT, "kinect_vo", "src"))
from kinect_vo_tools import trajectory_metrics as tm  # noqa: E402
from kinect_vo_tools import tum  # noqa: E402

ACCEPTED = {"accepted", "accept", "ok", "closed", "added"}
#: [m] a false loop between keyframes this far apart cannot be a wide-baseline view of one place.
FAR_M = 1.0


RUNNER = {"path": None}


def runner() -> str:
    path = RUNNER["path"] or shutil.which("kinect_vo_offline")
    if not path:
        sys.exit("kinect_vo_offline not on PATH: source .ws/devel/setup.bash first")
    return path


def runner_has_backend_switch() -> bool:
    help_text = subprocess.run([runner(), "--help"], capture_output=True, text=True)
    return "--backend" in (help_text.stdout + help_text.stderr)


def parse_case(spec: str) -> Dict:
    path, _, loops = spec.partition("@")
    path = os.path.abspath(path)
    name = os.path.basename(path.rstrip("/"))
    loops_n = int(loops) if loops else 1
    return {"name": name + (f"_x{loops_n}" if loops_n > 1 else ""), "dataset": path, "loops": loops_n}


def loop_span_s(dataset: str) -> float:
    """The stamp shift of one loop of kinect_vo_offline --loops (offline_run.cpp: the span of the sequence's
    colour stamps times n / (n - 1))."""
    stamps = [float(a.t_rgb) for a in tum.read_associations(dataset, strict=True)]
    n = len(stamps)
    return (stamps[-1] - stamps[0]) * n / (n - 1) if n > 1 else 1.0 / 30.0


def run_offline(case: Dict, backend: Optional[str], out: str, config_args: List[str], seed: int) -> Dict:
    """Runs the offline runner once; returns its summary.json with the child's CPU time and peak memory."""
    if os.path.exists(out):
        shutil.rmtree(out)
    cmd = [runner(), "--dataset", case["dataset"], "--out", out, "--sequential", "--quiet", "--seed", str(seed),
           *config_args]
    if case["loops"] > 1:
        cmd += ["--loops", str(case["loops"])]
    if backend is not None:
        cmd += ["--backend", backend]
    started = time.time()
    with open(os.path.join(os.path.dirname(out), os.path.basename(out) + ".log"), "w") as log:
        process = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(process.pid, 0)
    process.returncode = os.waitstatus_to_exitcode(status)
    if process.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {process.returncode} (see {out}.log)")
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    frames = max(int(summary.get("frames_in", 0)), 1)
    summary["_cpu_s"] = usage.ru_utime + usage.ru_stime
    summary["_cpu_ms_per_frame"] = 1e3 * summary["_cpu_s"] / frames
    summary["_max_rss_mb"] = usage.ru_maxrss / 1024.0
    summary["_wall_s"] = time.time() - started
    summary["_command"] = " ".join(cmd)
    return summary


def end_point_error(gt: loop_labels.GroundTruth, est: tm.Trajectory) -> Dict[str, float]:
    """The estimate's motion from its first to its last pose against the true motion between the same stamps."""
    truth, ok = gt.at(est.stamps_s)
    poses = est.poses()[ok]
    truth = truth[ok]
    if len(poses) < 2:
        return {}
    rel_est = np.linalg.inv(poses[0]) @ poses[-1]
    rel_gt = np.linalg.inv(truth[0]) @ truth[-1]
    err = np.linalg.inv(rel_gt) @ rel_est
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(err[:3, :3]) - 1.0) / 2.0))))
    return {"end_error_m": float(np.linalg.norm(err[:3, 3])), "end_rotation_error_deg": angle,
            "true_end_distance_m": float(np.linalg.norm(rel_gt[:3, 3]))}


def trajectory_figures(gt: loop_labels.GroundTruth, path: str) -> Optional[Dict[str, float]]:
    if not os.path.exists(path):
        return None
    est = tm.load_tum_trajectory(path, warn=lambda message: None)
    truth = tm.Trajectory(gt.stamps, gt.poses[:, :3, 3], _quaternions(gt.poses), name="groundtruth")
    ev = tm.evaluate_trajectories(truth, est)
    figures = {"poses": len(est), "associated": ev.associated_count, "ate_rmse_m": ev.ate["rmse"],
               "rpe_translation_m_per_s": tm.summary_statistics(ev.rpe_per_second.translation_errors_m)["rmse"],
               "rpe_rotation_deg_per_s": tm.summary_statistics(ev.rpe_per_second.rotation_errors_deg)["rmse"]}
    figures.update(end_point_error(gt, est))
    return figures


def _quaternions(poses: np.ndarray) -> np.ndarray:
    out = np.zeros((len(poses), 4))
    for k, r in enumerate(poses[:, :3, :3]):
        w = math.sqrt(max(0.0, 1.0 + r[0, 0] + r[1, 1] + r[2, 2])) / 2.0
        x = math.copysign(math.sqrt(max(0.0, 1.0 + r[0, 0] - r[1, 1] - r[2, 2])) / 2.0, r[2, 1] - r[1, 2])
        y = math.copysign(math.sqrt(max(0.0, 1.0 - r[0, 0] + r[1, 1] - r[2, 2])) / 2.0, r[0, 2] - r[2, 0])
        z = math.copysign(math.sqrt(max(0.0, 1.0 - r[0, 0] - r[1, 1] + r[2, 2])) / 2.0, r[1, 0] - r[0, 1])
        out[k] = (x, y, z, w)
    return out


def read_loops(path: str) -> List[Dict[str, str]]:
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return [row for row in csv.DictReader(line for line in f if not line.startswith("#"))]


def loop_figures(gt: loop_labels.GroundTruth, run_dir: str, min_gap_s: float) -> Optional[Dict]:
    """Loops found / accepted / false, recall and precision, time per query, from loops.csv and keyframes.txt."""
    loops_csv = os.path.join(run_dir, "loops.csv")
    if not os.path.exists(loops_csv):
        return None
    rows = read_loops(loops_csv)
    accepted = [r for r in rows if r.get("outcome", "").strip().lower() in ACCEPTED]
    figures: Dict = {"candidates": len(rows), "accepted": len(accepted)}
    queries = {}
    for r in rows:
        queries.setdefault(r.get("query_id"), 0.0)
        queries[r.get("query_id")] += float(r.get("verify_ms") or 0.0)
    if queries:
        per_query = np.array(list(queries.values()))
        figures.update({"queries_with_candidates": len(queries), "verify_ms_per_query_median": float(np.median(per_query)),
                        "verify_ms_per_query_p95": float(np.percentile(per_query, 95)),
                        "verify_ms_per_query_max": float(per_query.max())})
    false_loops = []
    true_accepted_queries = set()
    if accepted:
        q_poses, q_ok = gt.at([float(r["query_stamp"]) for r in accepted])
        c_poses, c_ok = gt.at([float(r["candidate_stamp"]) for r in accepted])
        for r, qp, cp, ok in zip(accepted, q_poses, c_poses, q_ok & c_ok):
            if ok and loop_labels.same_place(qp, cp):
                true_accepted_queries.add(float(r["query_stamp"]))
            else:
                false_loops.append({k: r.get(k) for k in ("query_id", "candidate_id", "query_stamp", "candidate_stamp",
                                                           "inliers", "score", "by_appearance", "by_pose")}
                                   | {"distance_m": float(np.linalg.norm(qp[:3, 3] - cp[:3, 3])) if ok else None})
    figures["false"] = len(false_loops)
    # Of those, the ones between places more than FAR_M apart (aliased rooms, not a wide baseline of one place).
    figures["false_far"] = sum(1 for f in false_loops if f["distance_m"] is None or f["distance_m"] > FAR_M)
    figures["false_loops"] = false_loops[:50]
    figures["precision"] = (len(accepted) - len(false_loops)) / len(accepted) if accepted else None
    # Rejected candidates that were true places (what verification threw away) and appearance/pose sources.
    figures["by_appearance"] = sum(1 for r in rows if r.get("by_appearance", "0").strip() in ("1", "true"))
    figures["by_pose"] = sum(1 for r in rows if r.get("by_pose", "0").strip() in ("1", "true"))
    reasons: Dict[str, int] = {}
    for r in rows:
        if r not in accepted:
            reasons[r.get("reason", "") or "?"] = reasons.get(r.get("reason", "") or "?", 0) + 1
    figures["rejected_reasons"] = reasons
    keyframes_txt = os.path.join(run_dir, "keyframes.txt")
    if os.path.exists(keyframes_txt):
        stamps = np.array(loop_labels.read_stamps(keyframes_txt))
        poses, ok = gt.at(stamps)
        stamps, poses = stamps[ok], poses[ok]
        pairs = loop_labels.revisit_pairs(stamps, poses, min_gap_s=min_gap_s)
        revisiting = sorted(set(float(stamps[j]) for j in pairs[:, 1]))
        found = [s for s in revisiting if any(abs(s - q) < 1e-4 for q in true_accepted_queries)]
        figures.update({"keyframes": int(len(stamps)), "revisit_pairs": int(len(pairs)),
                        "revisiting_keyframes": len(revisiting),
                        "recall": len(found) / len(revisiting) if revisiting else None})
    return figures


def backend_timing(summary: Dict) -> Dict:
    """The back-end's own timing entries of summary.json (whatever it names *optim* / *query* / *loop*)."""
    out = {}

    def walk(prefix, value):
        if isinstance(value, dict):
            for k, v in value.items():
                walk(f"{prefix}{k}.", v)
        elif isinstance(value, (int, float)) and any(w in prefix for w in ("optim", "query", "loop", "backend")):
            out[prefix.rstrip(".")] = value
    walk("", {k: v for k, v in summary.items() if not k.startswith("_")})
    return out


def evaluate_case(case: Dict, backends: List[Optional[str]], out: str, config_args: List[str], seed: int,
                  min_gap_s: float, keep: bool, log=print) -> Dict:
    gt_path = os.path.join(case["dataset"], "groundtruth.txt")
    span = loop_span_s(case["dataset"]) if case["loops"] > 1 else 0.0
    gt = loop_labels.GroundTruth.load(gt_path, case["loops"], span)
    result = {"case": case["name"], "dataset": case["dataset"], "loops": case["loops"], "runs": {}}
    scenario = os.path.join(case["dataset"], "scenario.json")
    if os.path.exists(scenario):
        with open(scenario) as f:
            result["scenario"] = {k: v for k, v in json.load(f).items() if k != "key"}
    labels = loop_labels.revisit_pairs(gt.stamps, gt.poses, min_gap_s=min_gap_s)
    result["groundtruth_revisit_pairs"] = int(len(labels))
    result["groundtruth_revisiting_poses"] = len(set(labels[:, 1].tolist()))
    for backend in backends:
        label = backend or "off"
        run_dir = os.path.join(out, "runs", case["name"], label)
        os.makedirs(os.path.dirname(run_dir), exist_ok=True)
        log(f"{case['name']}: backend {label} ...")
        summary = run_offline(case, backend, run_dir, config_args, seed)
        run = {"command": summary["_command"], "frames_in": summary.get("frames_in"),
               "frames_lost": summary.get("frames_lost"), "cpu_ms_per_frame": summary["_cpu_ms_per_frame"],
               "vo_cpu_ms_median": summary.get("vo_cpu_ms_median"), "peak_rss_mb": summary.get("peak_rss_mb"),
               "wall_s": summary["_wall_s"], "backend_timing": backend_timing(summary)}
        run["trajectory"] = trajectory_figures(gt, os.path.join(run_dir, "trajectory.txt"))
        run["trajectory_vo"] = trajectory_figures(gt, os.path.join(run_dir, "trajectory_vo.txt"))
        run["loops"] = loop_figures(gt, run_dir, min_gap_s)
        result["runs"][label] = run
        if not keep:
            for name in os.listdir(run_dir):
                if name not in ("summary.json", "loops.csv", "keyframes.txt", "trajectory.txt", "trajectory_vo.txt"):
                    path = os.path.join(run_dir, name)
                    shutil.rmtree(path) if os.path.isdir(path) else os.remove(path)
    return result


def fmt(value, digits=4, scale=1.0) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "-"
    if isinstance(value, int):
        return str(value)
    return f"{value * scale:.{digits}f}"


def report_markdown(results: List[Dict]) -> str:
    lines = ["# Back-end evaluation (test/sim/evaluate_backend.py)", "",
             "ATE: RMSE after SE(3) alignment; RPE per second (RMSE); end error: motion first to last pose against "
             "the truth, no alignment. Loops: candidates / accepted / false (accepted, not the same place by the "
             "ground truth: 0.5 m, 30 deg).", "",
             "| case | backend | frames (lost) | ATE [m] | RPE [m/s, deg/s] | end error [m, deg] | VO-alone trajectory "
             "of the run: ATE, end error [m] | loops cand. / acc. / false (> 1 m apart) | recall / precision | verify ms per query "
             "(median / max) | CPU ms per frame | peak RSS [MB] |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in results:
        for label, run in r["runs"].items():
            t = run["trajectory"] or {}
            v = run["trajectory_vo"] or {}
            lp = run["loops"] or {}
            loops = (f"{lp.get('candidates')} / {lp.get('accepted')} / {lp.get('false')} ({lp.get('false_far')})"
                     if lp else "-")
            rp = f"{fmt(lp.get('recall'), 2)} / {fmt(lp.get('precision'), 2)}" if lp else "-"
            vq = (f"{fmt(lp.get('verify_ms_per_query_median'), 2)} / {fmt(lp.get('verify_ms_per_query_max'), 2)}"
                  if lp.get("verify_ms_per_query_median") is not None else "-")
            lines.append(
                f"| {r['case']} | {label} | {run['frames_in']} ({run['frames_lost']}) | {fmt(t.get('ate_rmse_m'))} | "
                f"{fmt(t.get('rpe_translation_m_per_s'))}, {fmt(t.get('rpe_rotation_deg_per_s'), 3)} | "
                f"{fmt(t.get('end_error_m'))}, {fmt(t.get('end_rotation_error_deg'), 3)} | "
                f"{(fmt(v.get('ate_rmse_m')) + ', ' + fmt(v.get('end_error_m'))) if v else '-'} | {loops} | {rp} | "
                f"{vq} | {fmt(run['cpu_ms_per_frame'], 1)} | {fmt(run['peak_rss_mb'], 0)} |")
    lines.append("")
    lines.append("Ground-truth revisits (pairs of poses > min gap apart that see the same place, the camera having "
                 "left it in between): " + ", ".join(f"{r['case']} {r['groundtruth_revisit_pairs']} pairs, "
                                                     f"{r['groundtruth_revisiting_poses']} poses" for r in results))
    timing = [(r["case"], label, run["backend_timing"]) for r in results for label, run in r["runs"].items()
              if run["backend_timing"]]
    if timing:
        lines += ["", "Back-end timing entries of summary.json:", ""]
        for case, label, entries in timing:
            lines.append(f"- {case} ({label}): " + ", ".join(f"{k} {v}" for k, v in sorted(entries.items())))
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("cases", nargs="+", help="TUM directories, each optionally DIR@LOOPS")
    parser.add_argument("--out", required=True)
    parser.add_argument("--backend", default="off,on", help="comma-separated settings to run (default off,on)")
    group = parser.add_mutually_exclusive_group()
    group.add_argument("--preset", help="kinect_vo_offline --preset (default: the default configuration)")
    group.add_argument("--config", help="kinect_vo_offline --config")
    parser.add_argument("--urdf", help="kinect_vo_offline --urdf (the camera mount)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--min-gap", type=float, default=loop_labels.MIN_GAP_S,
                        help="seconds two keyframes must be apart to count as a revisit")
    parser.add_argument("--keep", action="store_true", help="keep the runners' whole output directories")
    parser.add_argument("--runner", help="the kinect_vo_offline to run (default: the one on PATH)")
    args = parser.parse_args(argv)
    RUNNER["path"] = args.runner
    config_args = (["--preset", args.preset] if args.preset else []) + (["--config", args.config] if args.config else [])
    if args.urdf:
        config_args += ["--urdf", args.urdf]
    wanted = [b.strip() for b in args.backend.split(",") if b.strip()]
    if runner_has_backend_switch():
        backends: List[Optional[str]] = wanted
    else:
        print("kinect_vo_offline has no --backend (the back-end has not landed): VO alone only", file=sys.stderr)
        backends = [None]
    os.makedirs(args.out, exist_ok=True)
    results = []
    for spec in args.cases:
        results.append(evaluate_case(parse_case(spec), backends, args.out, config_args, args.seed, args.min_gap,
                                     args.keep))
        with open(os.path.join(args.out, "results.json"), "w") as f:
            json.dump(results, f, indent=1)
        with open(os.path.join(args.out, "report.md"), "w") as f:
            f.write(report_markdown(results))
    print(report_markdown(results))
    return 0


if __name__ == "__main__":
    sys.exit(main())
