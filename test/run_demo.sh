#!/usr/bin/env bash
# The main job on the data shipped in the repo: visual odometry over the sample sequence in bags/, then its
# evaluation against the motion-capture ground truth. Expects the workspace to be sourced (setup.sh does it).
#   test/run_demo.sh [OUT_DIR]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="${1:-$ROOT/demo_out}"
DATA="$ROOT/bags/tum_fr1_rpy_sample"
mkdir -p "$OUT"
kinect_vo_offline --dataset "$DATA" --out "$OUT"
kinect_vo_evaluate "$DATA/groundtruth.txt" "$OUT/trajectory.txt" --out "$OUT/evaluation"
echo "demo: trajectory, per-frame log and evaluation report in $OUT (open $OUT/evaluation/report.md)"
