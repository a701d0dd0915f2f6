#!/usr/bin/env bash
# What a user sees: the sample played through the graph (back-end on, five passes so loops close) with rviz under
# Xvfb, and a screenshot of the whole screen after SECONDS. Needs the workspace sourced, Xvfb and ImageMagick's import.
#   rviz/screenshot.sh OUT.png [SECONDS=50] [RVIZ_CONFIG=rviz/kinect_vo.rviz]
# rviz/kinect_vo_backend.png is this with the shipped view; rviz/kinect_vo_backend_close.png with the map and the
# robot model hidden and the view at 0.5 m from the camera (the keyframes and loops of the sample lie within ~20 cm).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
OUT="$(realpath -m "$1")"
WAIT="${2:-50}"
CONFIG="$(realpath -m "${3:-$ROOT/rviz/kinect_vo.rviz}")"
PY=/usr/bin/python3
# A master and a display of our own, so a running roscore or X server is left alone.
PORT=$("$PY" -c 'import socket; s = socket.socket(); s.bind(("", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://localhost:$PORT"
DISPLAY_NUMBER=$((70 + RANDOM % 50))
export DISPLAY=":$DISPLAY_NUMBER"
Xvfb "$DISPLAY" -screen 0 1280x800x24 > /dev/null 2>&1 &
XVFB=$!
trap 'kill "$XVFB" 2> /dev/null || true' EXIT
sleep 2
roslaunch -p "$PORT" kinect_vo_bringup dataset.launch dataset:="$ROOT/bags/tum_fr1_rpy_sample" loop:=true \
  loop_count:=5 rate:=10 backend:=true > /dev/null 2>&1 &
LAUNCH=$!
sleep 3
rviz -d "$CONFIG" -f map > /dev/null 2>&1 &
RVIZ=$!
sleep "$WAIT"
import -window root "$OUT"
kill "$RVIZ" 2> /dev/null || true
kill -INT "$LAUNCH" 2> /dev/null || true
wait "$LAUNCH" 2> /dev/null || true
echo "screenshot: $OUT"
