#!/usr/bin/python3
"""The fault-injection run over the core (kinect_vo_offline): builds the corpus from a real sequence, runs the
offline runner on every kind and on the clean sequence, and prints one table (kinds, frames tried, crashes, NaN
outputs, corrupted frames wrongly integrated into the map, frames to recover, deviation from the clean run).

    source <ws>/devel/setup.bash
    test/fault_injection/run_fault_injection.py [--source DIR] [--frames N] [--work DIR] [--json FILE]

Default: all 200 frames of ../shared/data/tum_fr1_rpy_a when it is there, else the 60 of bags/tum_fr1_rpy_sample.
Exits 1 when any kind breaks its limits (fault_report.LIMITS) or is missing. The CI version is
test_fault_injection_core.py (30 frames per kind)."""
import argparse
import csv
import json
import math
import os
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
sys.path.insert(0, HERE)
import fault_report  # noqa: E402
import make_corpus  # noqa: E402



def runner():
    path = shutil.which("kinect_vo_offline")
    if path is None:
        raise RuntimeError("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return path


def non_finite(text):
    """Count of nan / inf tokens in a text output."""
    count = 0
    for token in text.replace(",", " ").split():
        try:
            if not math.isfinite(float(token)):
                count += 1
        except ValueError:
            pass
    return count


def run_offline(kind_dir, out_dir, seed=1, timeout=600):
    """Runs the offline runner; returns (returncode, stderr, states, positions, nan count, map poses)."""
    run = subprocess.run([runner(), "--dataset", kind_dir, "--out", out_dir, "--quiet", "--seed", str(seed)],
                         capture_output=True, text=True, timeout=timeout)
    states, nan, map_poses = [], 0, None
    frames_csv = os.path.join(out_dir, "frames.csv")
    if os.path.exists(frames_csv):
        with open(frames_csv) as f:
            rows = list(csv.DictReader(f))
        states = [r["state"] for r in rows]
        # The reason column is text; every other column is a number.
        nan += sum(non_finite(",".join(v for k, v in r.items() if k not in ("state", "reason"))) for r in rows)
    traj = os.path.join(out_dir, "trajectory.txt")
    by_stamp = {}
    if os.path.exists(traj):
        text = open(traj).read()
        nan += non_finite(text)
        for line in text.splitlines():
            if line.startswith("#") or not line.strip():
                continue
            v = line.split()
            by_stamp.setdefault(v[0], []).append(tuple(float(x) for x in v[1:4]))
    summary = os.path.join(out_dir, "summary.json")
    if os.path.exists(summary):
        text = open(summary).read()
        nan += non_finite(text.replace(":", " "))
        map_poses = json.loads(text).get("map_poses")
    return run, states, by_stamp, nan, map_poses


def judge_kind(kind_dir, out_dir, clean_positions, seed=1):
    meta = json.load(open(os.path.join(kind_dir, "fault.json")))
    run, states, by_stamp, nan, map_poses = run_offline(kind_dir, out_dir, seed)
    crashed = run.returncode < 0 or (run.returncode != 0 and meta["run"] != "refused")
    if meta["run"] == "refused":
        # The runner must say why it will not run the directory, and exit with an error instead of crashing.
        refused_cleanly = run.returncode > 0 and run.stderr.strip() != ""
        n = len(meta["frames"])
        states = states if len(states) == n else ["REJECTED"] * n
        row = fault_report.judge(meta, states, [None] * n, [False] * n, None, nan, not refused_cleanly)
        row["note"] = run.stderr.strip().splitlines()[-1] if run.stderr.strip() else ""
        row["bad_states"] = {"refused by the runner": n} if refused_cleanly else row["bad_states"]
        return row
    n = len(meta["frames"])
    if len(states) != n:
        crashed = True
        states = (states + ["CRASHED"] * n)[:n]
    # Poses by stamp (the runner writes one per frame in order); fall back to order for repeated stamps.
    order = {}
    positions = []
    for f in meta["frames"]:
        key = f"{f['stamp']:.6f}"
        seen = order.get(key, 0)
        order[key] = seen + 1
        poses = by_stamp.get(key, [])
        positions.append(poses[seen] if seen < len(poses) else None)
    integrated = [s in ("TRACKING", "RECOVERED") for s in states]
    row = fault_report.judge(meta, states, positions,
                             [s in fault_report.TRACKED for s in states], clean_positions, nan, crashed)
    # The map holds exactly the integrated frames: nothing else slipped in.
    if map_poses is not None and map_poses != sum(integrated):
        row["wrongly_integrated"] += abs(map_poses - sum(integrated))
    row["note"] = ""
    return row


def run_all(source, frames, work, kinds=None, spacing=12, seed=1):
    corpus = os.path.join(work, "corpus")
    src = make_corpus.Source(source, frames)
    builders = make_corpus.build_kinds(src, spacing)
    clean = make_corpus.KindWriter(src, corpus, "clean", "the source frames unchanged", make_corpus.DEGRADED)
    for i in range(len(src)):
        clean.add(i)
    clean.write()
    chosen = kinds or list(builders)
    writers = {k: builders[k](corpus) for k in chosen}
    for w in writers.values():
        w.write()
    # Faults that exist only as ROS messages are the rostest's (fault_injection.test); offline they are clean.
    chosen = [k for k in chosen if not writers[k].meta["ros_only"]]
    clean_meta = json.load(open(os.path.join(corpus, "clean", "fault.json")))
    _, states, by_stamp, _, _ = run_offline(os.path.join(corpus, "clean"), os.path.join(work, "out", "clean"), seed)
    clean_positions = {}
    for f, s in zip(clean_meta["frames"], states):
        p = by_stamp.get(f"{f['stamp']:.6f}")
        if p and s in fault_report.TRACKED:
            clean_positions[f["source"]] = p[0]
    rows = []
    for k in chosen:
        rows.append(judge_kind(os.path.join(corpus, k), os.path.join(work, "out", k), clean_positions, seed))
    return rows


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--source", default=make_corpus.default_source())
    p.add_argument("--frames", type=int, default=200)
    p.add_argument("--spacing", type=int, default=12)
    p.add_argument("--kinds", default="")
    p.add_argument("--work", default="", help="keep corpus and outputs here (default: a temporary directory)")
    p.add_argument("--json", default="", help="also write the figures as JSON")
    a = p.parse_args()
    work = a.work or tempfile.mkdtemp(prefix="fault_injection_")
    rows = run_all(a.source, a.frames, work, [k for k in a.kinds.split(",") if k] or None, a.spacing)
    print(f"source {os.path.relpath(a.source, REPO)}, {a.frames} frames per kind, single faults every "
          f"{a.spacing} frames\n")
    print(fault_report.table(rows))
    # The limits of fault_report.LIMITS, and every kind of the run there (a kind that vanished fails too).
    wanted = [k for k in a.kinds.split(",") if k]
    bad = fault_report.all_problems(rows, ros=False,
                                    expected=[k for k in wanted if k in fault_report.expected_kinds(False)] or None)
    for kind, what in bad.items():
        print(f"PROBLEM {kind}: {'; '.join(what)}")
    if a.json:
        json.dump(rows, open(a.json, "w"), indent=1)
    if not a.work:
        shutil.rmtree(work, ignore_errors=True)
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
