#!/usr/bin/env bash
# Benchmark of the nodelet graph (not a test: the figures depend on the machine and its load).
#  1. Dropped frames at 30 Hz: the sample bag played RUNS times at its own rate (30 Hz) through playback.launch
#     (CLAHE on, the default configuration, the map server when octomap_sink is built); per run the frames that
#     reached the estimator, the drops the graph counted itself, and the dropped percentage.
#  2. Memory over loops: the DatasetPlayer plays DATASET LOOPS times at 30 Hz with time running forward (no reset
#     between loops); the nodelet manager's resident memory (VmRSS) is read at the end of every loop. --loops 0
#     skips it.
# Expects the workspace to be sourced.
#   test/benchmark_graph.sh [--runs N] [--loops N] [--dataset DIR] [--out DIR] [--no-map]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
PY=/usr/bin/python3
RUNS=3
LOOPS=20
DATASET="$ROOT/bags/tum_fr1_rpy_sample"
OUT="$ROOT/benchmark_out"
MAP=auto
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) RUNS="$2"; shift 2 ;;
    --loops) LOOPS="$2"; shift 2 ;;
    --dataset) DATASET="$(cd "$2" && pwd)"; shift 2 ;;
    --out) OUT="$2"; shift 2 ;;
    --no-map) MAP=false; shift ;;
    *) echo "usage: $0 [--runs N] [--loops N] [--dataset DIR] [--out DIR] [--no-map]" >&2; exit 2 ;;
  esac
done
mkdir -p "$OUT"
OUT="$(cd "$OUT" && pwd)"
if [ "$MAP" = auto ]; then
  MAP=false
  if rospack find octomap_sink >/dev/null 2>&1; then MAP=true; fi
fi
free_port() { "$PY" -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])'; }
BAG="$ROOT/bags/tum_fr1_rpy_sample.bag"
BAG_FRAMES=$("$PY" -c 'import rosbag, sys; print(rosbag.Bag(sys.argv[1]).get_message_count("camera/rgb/image_raw/compressed"))' "$BAG")

echo "== dropped frames at 30 Hz: $(basename "$BAG") ($BAG_FRAMES frames), $RUNS runs, map server: $MAP, $(nproc) cores"
for run in $(seq 1 "$RUNS"); do  # none with --runs 0
  PORT=$(free_port)
  dir="$OUT/drop_run$run"
  rm -rf "$dir"
  ROS_MASTER_URI="http://localhost:$PORT" roslaunch -p "$PORT" kinect_vo_bringup playback.launch bag:="$BAG" \
    out:="$dir" map:="$MAP" expected_frames:="$BAG_FRAMES" > "$OUT/drop_run$run.log" 2>&1 || true
  "$PY" - "$dir/summary.json" "$run" "$(cut -d' ' -f1 /proc/loadavg)" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
print(f"run {sys.argv[2]}: {s['status_messages']}/{s['expected_frames']} frames reached the estimator, "
      f"{s['dropped_frames_reported']} drops counted by the graph, dropped {s['dropped_percent']:.1f} % "
      f"(load average before: {sys.argv[3]})")
EOF
done

if [ "$LOOPS" -eq 0 ]; then
  echo "logs and per-run results in $OUT"
  exit 0
fi
# The frames the player reads, by the C++ reader's rules (kinect_vo_tools.tum).
FRAMES=$("$PY" -c 'import sys; from kinect_vo_tools import tum; print(len(tum.read_associations(sys.argv[1])))' \
  "$DATASET")
echo "== manager memory over $LOOPS loops of $(basename "$DATASET") ($FRAMES frames per loop) at 30 Hz, time running forward"
PORT=$(free_port)
export ROS_MASTER_URI="http://localhost:$PORT"
rm -rf "$OUT/memory"
roslaunch -p "$PORT" kinect_vo_bringup dataset.launch dataset:="$DATASET" loop:=true loop_count:="$LOOPS" \
  preload:=true out:="$OUT/memory" map:="$MAP" expected_frames:=$((FRAMES * LOOPS)) > "$OUT/memory.log" 2>&1 &
LAUNCH_PID=$!
"$PY" - "$DATASET" "$LOOPS" <<'EOF'
"""Reads the manager's VmRSS whenever vo/status crosses into the next loop (stamps advance by one pass per loop)."""
import os, sys, time, xmlrpc.client
import rosgraph, rospy
from kinect_vo_msgs.msg import VoStatus
from kinect_vo_tools import tum
from std_msgs.msg import Bool

dataset, loops = sys.argv[1], int(sys.argv[2])
stamps = [a.rgb_stamp for a in tum.read_associations(dataset)]
pass_length = stamps[-1] - stamps[0] + (stamps[-1] - stamps[0]) / max(1, len(stamps) - 1)
rospy.init_node("benchmark_memory", anonymous=True)
master = rosgraph.Master("/benchmark_memory")
pid = None
for _ in range(300):
    try:
        pid = xmlrpc.client.ServerProxy(master.lookupNode("/vo_manager")).getPid("/benchmark_memory")[2]
        break
    except Exception:
        time.sleep(0.1)
if pid is None:
    sys.exit("the nodelet manager did not start")

def rss_mb():
    with open(f"/proc/{pid}/status") as f:
        return next(int(l.split()[1]) for l in f if l.startswith("VmRSS")) / 1024.0

rows, state = [], {"loop": 0, "last": None}
done = {"flag": False}
def on_status(s):
    t = s.header.stamp.to_sec()
    loop = int((t - stamps[0]) // pass_length)  # the player shifts pass k by k pass lengths
    # Near the end of the last pass: the player frees its preloaded frames as soon as it sent the last one.
    last_of_pass = (t - stamps[0]) - loop * pass_length >= stamps[int(0.9 * (len(stamps) - 1))] - stamps[0]
    if loop > state["loop"] or (last_of_pass and loop == loops - 1 and not state.get("final")):
        # The first frame of the next pass (or 90 % into the last pass): one pass is complete.
        rows.append((state["loop"] + 1, rss_mb(), s.frames_processed, s.dropped_frames, s.segment, s.landmarks))
        state["final"] = loop == loops - 1 and last_of_pass
        state["loop"] = loop
    state["last"] = s
rospy.Subscriber("vo/status", VoStatus, on_status, queue_size=100)
rospy.Subscriber("player/done", Bool, lambda m: done.__setitem__("flag", done["flag"] or m.data), queue_size=1)
start = time.time()
print(f"manager pid {pid}, RSS at start {rss_mb():.0f} MB")
while not rospy.is_shutdown() and not done["flag"] and time.time() - start < 60 + loops * 30:
    time.sleep(0.2)
print("loop  RSS [MB]  frames processed  dropped  segment  landmarks")
for r in rows:
    print(f"{r[0]:4d}  {r[1]:8.1f}  {r[2]:16d}  {r[3]:7d}  {r[4]:7d}  {r[5]:9d}")
if len(rows) >= 2:
    rss = [r[1] for r in rows]
    print(f"RSS after loop 1: {rss[0]:.1f} MB, after loop {rows[-1][0]}: {rss[-1]:.1f} MB, change {rss[-1] - rss[0]:+.1f} MB "
          f"(min {min(rss):.1f}, max {max(rss):.1f}); target: within +-50 MB")
EOF
wait "$LAUNCH_PID" || true
echo "logs and per-run results in $OUT"
