#!/usr/bin/env bash
# The main job on the data shipped in the repo: the sample bag (120 real Kinect v1 frames, TUM fr1/rpy) played
# headless through the whole nodelet graph (playback.launch: front-end, pose estimator, map server when
# octomap_sink is built, robot_state_publisher), then the trajectory's evaluation against the motion capture.
# Expects the workspace to be sourced (setup.sh does it).
#   [DEMO_RATE=F] test/run_demo.sh [OUT_DIR]
# DEMO_RATE (default 1.0) is the bag's playback speed; the demo's test plays it slower so that a busy machine does
# not drop frames.
# OUT_DIR (default demo_out/) gets trajectory.txt (TUM, camera optical frame in odom), status.csv (one row per
# frame: state, reason, counts, ms per stage, dropped frames), summary.json, landmarks.pcd/.desc, map.bt (with the
# map server) and evaluation/ (report.md, metrics.json, plots).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="$(mkdir -p "${1:-$ROOT/demo_out}" && cd "${1:-$ROOT/demo_out}" && pwd)"
BAG="$ROOT/bags/tum_fr1_rpy_sample.bag"
GT="$ROOT/bags/tum_fr1_rpy_sample.groundtruth.txt"
PY=/usr/bin/python3
RATE="${DEMO_RATE:-1.0}"

MAP=false
if rospack find octomap_sink >/dev/null 2>&1; then MAP=true; fi
# A master of our own on a free port, so a running roscore (or another run) is left alone.
PORT=$("$PY" -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$PORT"
rm -f "$OUT/trajectory.txt" "$OUT/status.csv" "$OUT/summary.json" "$OUT/map.bt"

echo "demo: playing $(basename "$BAG") through the nodelet graph (map server: $MAP), results in $OUT"
roslaunch -p "$PORT" --screen kinect_vo_bringup playback.launch bag:="$BAG" out:="$OUT" map:="$MAP" \
  rate:="$RATE" expected_frames:=120 > "$OUT/roslaunch.log" 2>&1 || true
grep -E "run_recorder:" "$OUT/roslaunch.log" | sed 's/^.*run_recorder: /demo: /' || true
[ -s "$OUT/trajectory.txt" ] || { echo "demo: no trajectory was written, see $OUT/roslaunch.log" >&2; exit 1; }

kinect_vo_evaluate "$GT" "$OUT/trajectory.txt" --out "$OUT/evaluation"
echo "demo: trajectory, status log, map and evaluation report in $OUT (open $OUT/evaluation/report.md)"
