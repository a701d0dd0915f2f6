#!/usr/bin/env python3
"""Real-time benchmark of the staged pipeline (thread 2: mask, CLAHE, cloud, features; thread 3: local model,
match, RANSAC, landmark map; thread 4: OctoMap insertion) on the shared Kinect v1 sequences.

Per sequence and per configuration (ORB 200 / 500 / 2000, each with CLAHE on and off; 0.10 m map):
  - at 30 Hz pacing (--realtime 30, frames preloaded as a sensor hands them over): output Hz, dropped frames,
    latency frame-in -> pose-out (median, p99), per-stage median and p95 [ms], stage-2 and stage-3 totals beside
    the thesis's (METHOD.md 11.8);
  - unpaced with --preload: throughput including map insertion, beside OpenCV's RgbdOdometry on the same frames;
  - peak RSS.
Also: the target configuration at 30 Hz beside a busy-looping process pinned to core 0 (issue 18), warm-up
(per-frame VO time of the first 100 frames against the rest, over two passes), memory over
--memory-frames frames of a looped sequence with time running forward, and the nodelet graph's drops at 30 Hz
(test/benchmark_graph.sh).

Usage (after sourcing the workspace): /usr/bin/python3 kinect_vo/scripts/benchmark_realtime.py
    [--data DIR] [--out DIR] [--quick] [--memory-frames N] [--graph-runs N] [--orb 200,500,2000] [--sequences A,B]
Writes realtime.csv, realtime.png and realtime.md into --out (default: a temporary directory) and prints the
tables. Timing depends on the machine's load (printed): compare rows of one run.
"""
import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile

try:
    from kinect_vo_tools import benchmarking, tum
except ImportError:  # running from the source tree
    sys.path.insert(0, os.path.join(os.path.dirname(os.path.realpath(__file__)), "..", "src"))
    from kinect_vo_tools import benchmarking, tum

HERE = os.path.dirname(os.path.realpath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
DEFAULT_DATA = os.path.join(os.path.dirname(REPO), "shared", "data")

FRONTEND_STAGES = ["clahe", "mask", "cloud", "features"]           # thread 2
ESTIMATOR_STAGES = ["local_model", "match", "ransac", "integrate"]  # thread 3
STAGE_LABELS = {"clahe": "CLAHE", "mask": "mask", "cloud": "cloud", "features": "detect+extract",
                "local_model": "local model", "match": "match", "ransac": "RANSAC", "integrate": "landmarks",
                "map": "map insert"}
# METHOD.md 11.8: per-frame compute of thread 2 + thread 3 at 30 Hz output, on the thesis's machine [ms].
THESIS_STAGE23_MS = {(200, False): 14.7, (500, False): 14.0, (500, True): 34.0, (2000, True): 45.3}
TARGET = (500, True)  # the targets are for ORB 500 with CLAHE on
RATE_HZ = 30.0


def config_file(out_root, orb, clahe):
    name = f"orb{orb}_{'clahe' if clahe else 'noclahe'}"
    return name, benchmarking.write_config(os.path.join(out_root, name + ".yaml"), "default",
                                           {"features": {"max_features": orb},
                                            "contrast": {"clahe": "on" if clahe else "off"}})


def estimated_rows(out):
    return [r for r in benchmarking.read_csv(os.path.join(out, "frames.csv"))
            if r["state"] not in ("DROPPED", "SKIPPED")]


def stage_stats(rows):
    """Median and p95 [ms] of every stage, and of the thread-2 / thread-3 totals per frame."""
    per = {s: [float(r["ms_" + s]) for r in rows] for s in FRONTEND_STAGES + ESTIMATOR_STAGES}
    per["map"] = [float(r["ms_map"]) for r in rows if float(r["ms_map"]) > 0]
    per["stage2"] = [sum(float(r["ms_" + s]) for s in FRONTEND_STAGES) for r in rows]
    per["stage3"] = [sum(float(r["ms_" + s]) for s in ESTIMATOR_STAGES) for r in rows]
    # Thread CPU time: the work itself, without the time other processes held the cores.
    per["cpu2"] = [float(r["cpu_ms_frontend"]) for r in rows]
    per["cpu3"] = [float(r["cpu_ms_estimator"]) for r in rows]
    per["cpumap"] = [float(r["cpu_ms_map"]) for r in rows if float(r["ms_map"]) > 0]
    out = {}
    for k, v in per.items():
        out[k + "_median"] = benchmarking.percentile(v, 50)
        out[k + "_p95"] = benchmarking.percentile(v, 95)
    out["features_per_frame"] = statistics.median(int(r["features"]) for r in rows) if rows else 0
    return out


def rgbd_odometry(dataset, out, threads):
    """OpenCV RgbdOdometry's summary on the same frames, or None when the tool was not built."""
    import shutil
    exe = shutil.which("kinect_vo_rgbd_odometry_bench")
    if exe is None:
        return None
    args = [exe, "--dataset", dataset, "--out", out]
    if threads:
        args += ["--threads", str(threads)]
    subprocess.run(args, check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def busy_core_run(dataset, out, config, limit):
    """The target configuration paced at 30 Hz while a busy-looping process holds core 0 (what a robot's other
    work does to the pipeline); returns the runner's summary. The busy process is always stopped."""
    busy = subprocess.Popen(["taskset", "-c", "0", "/bin/sh", "-c", "while :; do :; done"])
    try:
        return benchmarking.run_runner(dataset, out, ["--config", config, "--preload", "--realtime", str(RATE_HZ),
                                                      *limit])
    finally:
        busy.kill()
        busy.wait()


def warmup(dataset, out_root, config, frames):
    """Per-frame VO time [ms] over two passes at 30 Hz (the second pass sees the same images again)."""
    out = os.path.join(out_root, "warmup")
    args = ["--config", config, "--preload", "--realtime", str(RATE_HZ), "--loops", "2"]
    if frames:
        args += ["--frames", str(frames)]
    summary = benchmarking.run_runner(dataset, out, args)
    rows = benchmarking.read_csv(os.path.join(out, "frames.csv"))
    per_pass = len(rows) // 2
    result = {"per_pass": per_pass, "dropped": summary["frames_dropped"], "series": []}
    windows = [w for w in [(0, 10), (10, 60), (60, 100), (100, per_pass)] if w[1] > w[0]]
    for p in range(2):
        part = rows[p * per_pass:(p + 1) * per_pass]
        est = [r for r in part if r["state"] not in ("DROPPED", "SKIPPED")]
        result["series"].append([float(r["cpu_ms_frontend"]) + float(r["cpu_ms_estimator"]) for r in est])
        for lo, hi in windows:
            w = [r for r in est if lo <= int(r["index"]) - p * per_pass < hi]
            if not w:
                continue
            key = f"pass{p + 1}_{lo}_{hi}"
            result[key] = {"vo": statistics.median(float(r["ms_vo"]) for r in w),
                           "cpu": statistics.median(float(r["cpu_ms_frontend"]) + float(r["cpu_ms_estimator"])
                                                    for r in w),
                           "stage2": statistics.median(sum(float(r["ms_" + s]) for s in FRONTEND_STAGES) for r in w),
                           "stage3": statistics.median(sum(float(r["ms_" + s]) for s in ESTIMATOR_STAGES) for r in w),
                           "model": statistics.median(int(r["model_size"]) for r in w)}
    return result, windows


def memory(dataset, out_root, config, frames, every):
    """RSS over `frames` frames of the looped sequence, unpaced, map on."""
    per_loop = len(tum.read_associations(dataset))  # the frames the runner reads, by the same rules
    loops = max(2, math.ceil(frames / per_loop))
    out = os.path.join(out_root, "memory")
    summary = benchmarking.run_runner(dataset, out, ["--config", config, "--preload", "--loops", str(loops),
                                                     "--rss-every", str(every)])
    # Samples taken while the stages ran (the last one, after they stopped, has freed the preloaded frames).
    samples = [(int(r["frame"]), float(r["rss_mb"]), int(r["landmarks"]), int(r["map_poses"]))
               for r in benchmarking.read_csv(os.path.join(out, "rss.csv")) if r["finished"] == "0"]
    # Growth from the end of the first pass (every buffer has reached its size) to the end.
    start = next((s for s in samples if s[0] >= per_loop), samples[0])
    end = samples[-1]
    growth_mb = end[1] - start[1]
    bytes_per_frame = growth_mb * 1024 * 1024 / max(1, end[0] - start[0])
    # Least-squares slope over the same span, less sensitive to one sample.
    span = [s for s in samples if s[0] >= start[0]]
    n = len(span)
    mx = sum(s[0] for s in span) / n
    my = sum(s[1] for s in span) / n
    var = sum((s[0] - mx) ** 2 for s in span)
    slope = sum((s[0] - mx) * (s[1] - my) for s in span) / var if var > 0 else 0.0
    return dict(frames=summary["frames_in"], loops=loops, per_loop=per_loop, samples=samples, start=start, end=end,
                growth_mb=growth_mb, bytes_per_frame=bytes_per_frame, slope_bytes_per_frame=slope * 1024 * 1024,
                growth_mb_per_10k=slope * 10000, peak_rss_mb=summary["peak_rss_mb"], fps=summary["output_hz"],
                map_occupied=summary["map_occupied_leaves"], map_memory_mb=summary["map_memory_mb"],
                lost=summary["frames_lost"])


def graph_drops(out_root, runs):
    """The nodelet graph on the sample bag at 30 Hz (test/benchmark_graph.sh): drops per run."""
    out = os.path.join(out_root, "graph")
    subprocess.run(["bash", os.path.join(REPO, "test", "benchmark_graph.sh"), "--runs", str(runs), "--loops", "0",
                    "--out", out], check=False, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = []
    for run in range(1, runs + 1):
        path = os.path.join(out, f"drop_run{run}", "summary.json")
        if os.path.exists(path):
            with open(path) as f:
                s = json.load(f)
            results.append((s["status_messages"], s["expected_frames"], s["dropped_frames_reported"],
                            s["dropped_percent"]))
    return results


def chart(path, rows, rgbd, warm, mem):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(15, 10))
    ax = axes[0][0]
    labels = [f"{r['sequence'][:8]}\nORB {r['orb']}{' C' if r['clahe'] else ''}" for r in rows]
    bottom = [0.0] * len(rows)
    for stage in FRONTEND_STAGES + ESTIMATOR_STAGES + ["map"]:
        values = [r[stage + "_median"] for r in rows]
        ax.bar(range(len(rows)), values, bottom=bottom, label=STAGE_LABELS[stage])
        bottom = [b + v for b, v in zip(bottom, values)]
    for i, r in enumerate(rows):
        ref = THESIS_STAGE23_MS.get((r["orb"], r["clahe"]))
        if ref:
            ax.plot([i - 0.4, i + 0.4], [ref, ref], "k--", lw=1)
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels(labels, fontsize=7)
    ax.set_ylabel("median ms per frame at 30 Hz (dashed: thesis, threads 2+3)")
    ax.legend(fontsize=7, ncol=3)
    ax.set_title("time per stage (C = CLAHE on)")

    ax = axes[0][1]
    ax.bar(range(len(rows)), [r["unpaced_fps"] for r in rows], color="tab:green", label="ours, unpaced, with map")
    for i, r in enumerate(rows):
        o = rgbd.get(r["sequence"])
        if o:
            ax.plot([i - 0.4, i + 0.4], [o["fps"]] * 2, "r-", lw=2,
                    label="OpenCV RgbdOdometry" if i == 0 else None)
    ax.axhline(90, color="k", ls=":", lw=1, label="target 90 fps")
    ax.set_xticks(range(len(rows)))
    ax.set_xticklabels(labels, fontsize=7)
    ax.set_ylabel("frames / s, preloaded")
    ax.legend(fontsize=7)
    ax.set_title("throughput")

    ax = axes[1][0]
    if warm:
        for p, series in enumerate(warm["series"]):
            ax.plot(series, lw=0.8, label=f"pass {p + 1}")
        ax.axvline(100, color="k", ls=":", lw=1)
        ax.legend(fontsize=7)
    ax.set_xlabel("frame in pass")
    ax.set_ylabel("VO CPU ms (thread 2 + thread 3)")
    ax.set_title("warm-up: per-frame VO time, two passes at 30 Hz")

    ax = axes[1][1]
    if mem:
        xs = [s[0] for s in mem["samples"]]
        ax.plot(xs, [s[1] for s in mem["samples"]], "b-", label="RSS [MB]")
        ax.set_xlabel("frame")
        ax.set_ylabel("RSS [MB]")
        ax2 = ax.twinx()
        ax2.plot(xs, [s[2] / 1000.0 for s in mem["samples"]], "g--", label="landmarks [1000]")
        ax2.set_ylabel("landmarks [1000]")
        ax.legend(loc="upper left", fontsize=7)
        ax2.legend(loc="lower right", fontsize=7)
    ax.set_title("memory over a looped sequence, time running forward")
    fig.tight_layout()
    fig.savefig(path, dpi=90)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", default=DEFAULT_DATA, help="directory of the shared sequences")
    parser.add_argument("--out", default=None, help="output directory (default: a new temporary one)")
    parser.add_argument("--quick", action="store_true",
                        help="100 frames per sequence, ORB 500 only, 2,000 memory frames, one graph run")
    parser.add_argument("--memory-frames", type=int, default=None, help="frames of the memory run (default 10000)")
    parser.add_argument("--graph-runs", type=int, default=None, help="nodelet graph runs at 30 Hz (default 3, 0: none)")
    parser.add_argument("--sequences", default=",".join(benchmarking.SEQUENCES))
    parser.add_argument("--orb", default=None, help="ORB feature caps to run, e.g. 500 (default 200,500,2000)")
    args = parser.parse_args()
    out_root = os.path.abspath(args.out or tempfile.mkdtemp(prefix="kinect_vo_realtime_"))
    os.makedirs(out_root, exist_ok=True)
    frames = 100 if args.quick else 0
    orbs = [int(n) for n in args.orb.split(",")] if args.orb else ([500] if args.quick else [200, 500, 2000])
    memory_frames = args.memory_frames if args.memory_frames is not None else (2000 if args.quick else 10000)
    graph_runs = args.graph_runs if args.graph_runs is not None else (1 if args.quick else 3)
    ratio_runs = 1 if args.quick else 3
    load_before = benchmarking.load_average()
    print(f"load average before: {load_before}; {os.cpu_count()} cores; results in {out_root}", file=sys.stderr)
    limit = ["--frames", str(frames)] if frames else []

    rows, rgbd, busy = [], {}, {}
    for sequence in args.sequences.split(","):
        dataset = os.path.join(args.data, sequence)
        # The ratio: RgbdOdometry and our target configuration (unpaced, preloaded, map on) run alternately,
        # so both see the same load; the median of the pairs' ratios counts.
        target_config = config_file(out_root, *TARGET)[1]
        pairs = []
        for rep in range(ratio_runs):
            o = rgbd_odometry(dataset, os.path.join(out_root, f"{sequence}_rgbd_odometry"), 0)
            if o is None:
                break
            ours = benchmarking.run_runner(dataset, os.path.join(out_root, f"{sequence}_ratio{rep}"),
                                           ["--config", target_config, "--preload", *limit])
            cpu = [float(r["cpu_ms_frontend"]) + float(r["cpu_ms_estimator"]) + float(r["cpu_ms_map"])
                   for r in estimated_rows(os.path.join(out_root, f"{sequence}_ratio{rep}"))]
            pairs.append((o["fps"], ours["output_hz"], o, statistics.median(cpu)))
        if pairs:
            o1 = rgbd_odometry(dataset, os.path.join(out_root, f"{sequence}_rgbd_odometry_1thread"), 1)
            o = pairs[-1][2]
            rgbd[sequence] = dict(fps=statistics.median(p[0] for p in pairs), ours_fps=statistics.median(
                p[1] for p in pairs), ratio=statistics.median(p[1] / p[0] for p in pairs), pairs=len(pairs),
                failures=o["failures"], threads=o["threads"], ms_median_1thread=o1["ms_median"],
                cpu_ms=statistics.median(p[2]["cpu_ms_median"] for p in pairs),
                ours_cpu_ms=statistics.median(p[3] for p in pairs))
            print(f"  {sequence} OpenCV RgbdOdometry: {rgbd[sequence]['fps']:.1f} fps ({o['threads']} threads), "
                  f"ours {rgbd[sequence]['ours_fps']:.1f} fps; {o1['ms_median']:.1f} ms/frame on one thread",
                  file=sys.stderr)
        b = busy_core_run(dataset, os.path.join(out_root, f"{sequence}_busy_core_30hz"), target_config, limit)
        busy[sequence] = dict(frames=b["frames_in"], dropped=b["frames_dropped"], output_hz=b["output_hz"],
                              latency_median=b["latency_ms_median"], latency_p99=b["latency_ms_p99"],
                              vo_cpu_ms_median=b["vo_cpu_ms_median"])
        print(f"  {sequence} busy core: {b['frames_dropped']} dropped, latency p99 {b['latency_ms_p99']:.1f} ms",
              file=sys.stderr)
        for orb in orbs:
            for clahe in (True, False):
                name, config = config_file(out_root, orb, clahe)
                paced_out = os.path.join(out_root, f"{sequence}_{name}_30hz")
                paced = benchmarking.run_runner(dataset, paced_out, ["--config", config, "--preload", "--realtime",
                                                                     str(RATE_HZ), *limit])
                unpaced_out = os.path.join(out_root, f"{sequence}_{name}_unpaced")
                unpaced = benchmarking.run_runner(dataset, unpaced_out, ["--config", config, "--preload", *limit])
                row = dict(sequence=sequence, orb=orb, clahe=clahe, frames=paced["frames_in"],
                           output_hz=paced["output_hz"],
                           dropped_percent=100.0 * paced["frames_dropped"] / max(1, paced["frames_in"]),
                           map_dropped=paced["frames_map_dropped"], lost=paced["frames_lost"],
                           latency_median=paced["latency_ms_median"], latency_p99=paced["latency_ms_p99"],
                           unpaced_fps=unpaced["output_hz"], unpaced_lost=unpaced["frames_lost"],
                           unpaced_latency_median=unpaced["latency_ms_median"],
                           vo_ms_median=paced["vo_ms_median"], vo_cpu_ms_median=paced["vo_cpu_ms_median"],
                           peak_rss_mb=max(paced["peak_rss_mb"], unpaced["peak_rss_mb"]),
                           map_occupied=unpaced["map_occupied_leaves"],
                           thesis_stage23=THESIS_STAGE23_MS.get((orb, clahe), ""),
                           **stage_stats(estimated_rows(paced_out)))
                ref = rgbd.get(sequence)
                row["ratio_rgbd"] = row["unpaced_fps"] / ref["fps"] if ref and ref["fps"] > 0 else ""
                row["load_average"] = benchmarking.load_average().split()[0]
                rows.append(row)
                print(f"  {sequence} {name}: 30 Hz -> {row['output_hz']:.1f} Hz, {row['dropped_percent']:.1f} % "
                      f"dropped, latency {row['latency_median']:.1f}/{row['latency_p99']:.1f} ms; unpaced "
                      f"{row['unpaced_fps']:.1f} fps", file=sys.stderr)

    first = os.path.join(args.data, args.sequences.split(",")[0])
    warm, windows = warmup(first, out_root, target_config, frames)
    mem = memory(first, out_root, target_config, memory_frames, 100 if args.quick else 500) if memory_frames else None
    graph = graph_drops(out_root, graph_runs) if graph_runs else []
    load_after = benchmarking.load_average()

    import csv
    with open(os.path.join(out_root, "realtime.csv"), "w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        writer.writeheader()
        writer.writerows(rows)

    def yes(v):
        return "yes" if v else "no"

    lines = [f"Load average before / after: {load_before} / {load_after}; {os.cpu_count()} cores; map 0.10 m; "
             f"frames preloaded.", "",
             "### At 30 Hz pacing, and unpaced", "",
             "| sequence | ORB | CLAHE | features | output [Hz] | dropped | map skipped | latency median / p99 [ms] "
             "| unpaced fps with map | x RgbdOdometry | peak RSS [MB] |",
             "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        ratio = f"{r['ratio_rgbd']:.2f}" if r["ratio_rgbd"] != "" else "-"
        lines.append(f"| `{r['sequence']}` | {r['orb']} | {'on' if r['clahe'] else 'off'} | "
                     f"{r['features_per_frame']:.0f} | {r['output_hz']:.1f} | {r['dropped_percent']:.1f} % | "
                     f"{r['map_dropped']} | {r['latency_median']:.1f} / {r['latency_p99']:.1f} | "
                     f"{r['unpaced_fps']:.1f} | {ratio} | {r['peak_rss_mb']:.0f} |")
    lines += ["", "### Per stage at 30 Hz, median / p95 [ms]", "",
              "| sequence | ORB | CLAHE | " + " | ".join(STAGE_LABELS[s] for s in FRONTEND_STAGES + ESTIMATOR_STAGES)
              + " | map insert | stage 2 | stage 3 | stage 2 CPU | stage 3 CPU | map CPU | thesis 2+3 |",
              "|---|---|---|" + "---|" * (len(FRONTEND_STAGES) + len(ESTIMATOR_STAGES) + 7)]
    for r in rows:
        cells = [f"{r[s + '_median']:.2f} / {r[s + '_p95']:.2f}"
                 for s in FRONTEND_STAGES + ESTIMATOR_STAGES + ["map", "stage2", "stage3", "cpu2", "cpu3", "cpumap"]]
        lines.append(f"| `{r['sequence']}` | {r['orb']} | {'on' if r['clahe'] else 'off'} | " + " | ".join(cells)
                     + f" | {r['thesis_stage23'] if r['thesis_stage23'] != '' else '-'} |")
    if rgbd:
        lines += ["", "### OpenCV RgbdOdometry (4.6, contrib rgbd, defaults) on the same frames, run alternately with "
                  "ours (ORB 500, CLAHE on, unpaced, map on)", "",
                  "| sequence | RgbdOdometry fps, all threads | ours fps | ratio (median of pairs) | pairs "
                  "| RgbdOdometry ms/frame, one thread | CPU ms/frame: RgbdOdometry / ours (threads 2+3+map) "
                  "| CPU ratio | its failed frames |", "|---|---|---|---|---|---|---|---|---|"]
        for s, o in rgbd.items():
            lines.append(f"| `{s}` | {o['fps']:.1f} | {o['ours_fps']:.1f} | {o['ratio']:.2f} | {o['pairs']} | "
                         f"{o['ms_median_1thread']:.1f} | {o['cpu_ms']:.1f} / {o['ours_cpu_ms']:.1f} | "
                         f"{o['cpu_ms'] / o['ours_cpu_ms']:.2f} | {o['failures']} |")
    lines += ["", f"### Warm-up (ORB 500, CLAHE on, 30 Hz, `{os.path.basename(first)}` twice, time running "
              f"forward; {warm['dropped']} dropped): median VO wall / VO CPU / stage 2 / stage 3 wall [ms], local "
              f"model size", "",
              "| frames | pass 1 | pass 2 |", "|---|---|---|"]
    for lo, hi in windows:
        cells = []
        for p in (1, 2):
            w = warm.get(f"pass{p}_{lo}_{hi}")
            cells.append(f"{w['vo']:.2f} / {w['cpu']:.2f} / {w['stage2']:.2f} / {w['stage3']:.2f}, {w['model']:.0f}"
                         if w else "-")
        lines.append(f"| {lo}-{hi - 1} | {cells[0]} | {cells[1]} |")
    if mem:
        lines += ["", f"### Memory: `{os.path.basename(first)}` looped {mem['loops']} times ({mem['frames']} frames, "
                  f"time running forward, map on, unpaced at {mem['fps']:.0f} fps, {mem['lost']} lost)", "",
                  "| frame | RSS [MB] | landmarks | poses |", "|---|---|---|---|"]
        step = max(1, len(mem["samples"]) // 12)
        for s in mem["samples"][::step] + ([mem["samples"][-1]] if (len(mem["samples"]) - 1) % step else []):
            lines.append(f"| {s[0]} | {s[1]:.1f} | {s[2]} | {s[3]} |")
        lines += ["", f"Growth from frame {mem['start'][0]} to {mem['end'][0]}: {mem['growth_mb']:+.1f} MB = "
                  f"{mem['bytes_per_frame']:.0f} bytes/frame (least-squares slope {mem['slope_bytes_per_frame']:.0f} "
                  f"bytes/frame, {mem['growth_mb_per_10k']:+.1f} MB per 10,000 frames); peak RSS "
                  f"{mem['peak_rss_mb']:.0f} MB; OctoMap {mem['map_memory_mb']:.1f} MB, {mem['map_occupied']} "
                  f"occupied leaves."]
    if busy:
        lines += ["", "### At 30 Hz beside a busy-looping process pinned to core 0 (ORB 500, CLAHE on, map on)", "",
                  "| sequence | frames | dropped | output [Hz] | latency median / p99 [ms] | VO CPU median [ms] |",
                  "|---|---|---|---|---|---|"]
        for s, b in busy.items():
            lines.append(f"| `{s}` | {b['frames']} | {b['dropped']} | {b['output_hz']:.1f} | "
                         f"{b['latency_median']:.1f} / {b['latency_p99']:.1f} | {b['vo_cpu_ms_median']:.2f} |")
    if graph:
        lines += ["", "### Nodelet graph at 30 Hz (sample bag, `test/benchmark_graph.sh`)", "",
                  "| run | frames reached the estimator | drops counted | dropped |", "|---|---|---|---|"]
        for i, g in enumerate(graph, 1):
            lines.append(f"| {i} | {g[0]} / {g[1]} | {g[2]} | {g[3]:.1f} % |")
    t = [r for r in rows if (r["orb"], r["clahe"]) == TARGET]
    if t:
        lines += ["", "### Targets (ORB 500, CLAHE on)", "", "| target | measured | met |", "|---|---|---|"]
        worst_drop = max(r["dropped_percent"] for r in t)
        lines.append(f"| 0 % dropped at 30 Hz, runner | {worst_drop:.1f} % | {yes(worst_drop == 0)} |")
        if graph:
            g = max(x[3] for x in graph)
            lines.append(f"| 0 % dropped at 30 Hz, nodelet graph | {g:.1f} % | {yes(g == 0)} |")
        fps = min(r["unpaced_fps"] for r in t)
        lines.append(f"| >= 90 fps unpaced incl. map | {fps:.1f} | {yes(fps >= 90)} |")
        ratios = [o["ratio"] for o in rgbd.values()]
        if ratios:
            lines.append(f"| >= 2.5x RgbdOdometry | {min(ratios):.2f}x | {yes(min(ratios) >= 2.5)} |")
        lm = max(r["latency_median"] for r in t)
        lp = max(r["latency_p99"] for r in t)
        lines.append(f"| latency median <= 20 ms | {lm:.1f} | {yes(lm <= 20)} |")
        lines.append(f"| latency p99 <= 40 ms | {lp:.1f} | {yes(lp <= 40)} |")
        cpu = max(r["vo_cpu_ms_median"] for r in t)
        lines.append(f"| VO CPU median <= 6 ms per frame (issue 18) | {cpu:.2f} | {yes(cpu <= 6)} |")
        if ratios:
            lines.append(f"| >= 4x RgbdOdometry (issue 18) | {min(ratios):.2f}x | {yes(min(ratios) >= 4)} |")
        if busy:
            dropped = max(b["dropped"] for b in busy.values())
            p99 = max(b["latency_p99"] for b in busy.values())
            lines.append(f"| busy core: 0 dropped, latency p99 <= 25 ms (issue 18) | {dropped} dropped, "
                         f"{p99:.1f} ms | {yes(dropped == 0 and p99 <= 25)} |")
        if mem:
            lines.append(f"| RSS growth <= 50 MB / 10k frames | {mem['growth_mb_per_10k']:+.1f} MB | "
                         f"{yes(mem['growth_mb_per_10k'] <= 50)} |")
    text = "\n".join(lines)
    with open(os.path.join(out_root, "realtime.md"), "w") as f:
        f.write(text + "\n")
    chart(os.path.join(out_root, "realtime.png"), rows, rgbd, warm, mem)
    print(text)
    print(f"\n(CSV, chart and every run in {out_root})")


if __name__ == "__main__":
    main()
