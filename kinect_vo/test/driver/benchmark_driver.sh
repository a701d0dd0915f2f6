#!/usr/bin/env bash
# The Kinect driver's own cost and drops at 30 Hz on the stand-in Kinect (a benchmark, not a test).
#
#   source .ws/devel/setup.bash
#   kinect_vo/test/driver/benchmark_driver.sh [--seconds N] [--dataset DIR|synthetic] [--subscribe infos|images]
#
# The driver measures inside itself, per published pair, the time from readFrame of each of its two frames to
# the end of publish (copy out of OpenNI, checks, pairing, publishing), and counts the frames it dropped itself:
# frames that never found a partner plus frames OpenNI had but the driver never read (gaps in the device's frame
# index). This script reads those figures from /diagnostics over a window after a warm-up.
#   --subscribe infos   (default) only the camera_info topics are subscribed: the streams run, and publishing the
#                       images costs what it costs with subscribers in the same manager (a pointer handed over)
#   --subscribe images  the images too, from this separate process: publish() then also serialises them for TCP
set -euo pipefail
export PATH="/usr/bin:/bin:$PATH"

SECONDS_RUN=20
WARMUP=4
DATASET=""
SUBSCRIBE=infos
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) SECONDS_RUN="$2"; shift 2 ;;
    --dataset) DATASET="$2"; shift 2 ;;
    --subscribe) SUBSCRIBE="$2"; shift 2 ;;
    *) echo "usage: $0 [--seconds N] [--dataset DIR|synthetic] [--subscribe infos|images]" >&2; exit 2 ;;
  esac
done
if [ -z "$DATASET" ]; then
  # The sample shipped in bags/ (real Kinect frames), else the synthetic scene.
  root="$(rospack find kinect_vo_bringup 2>/dev/null || true)"
  if [ -n "$root" ] && [ -f "$root/bags/tum_fr1_rpy_sample/associations.txt" ]; then
    DATASET="$root/bags/tum_fr1_rpy_sample"
  else
    DATASET=synthetic
  fi
fi

# A master of our own on a free port, so nothing else running here is disturbed.
PORT=$(/usr/bin/python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
export ROS_MASTER_URI="http://127.0.0.1:$PORT"
LOG="$(mktemp -d)"
roslaunch -p "$PORT" kinect_vo_bringup kinect_driver.launch standin:="$DATASET" manager:=benchmark_manager \
  > "$LOG/launch.log" 2>&1 &
LAUNCH_PID=$!
cleanup() {
  kill -TERM "$LAUNCH_PID" 2>/dev/null || true  # (SIGINT is ignored by background jobs of a script)
  wait "$LAUNCH_PID" 2>/dev/null || true
  rm -rf "$LOG"
}
trap cleanup EXIT

echo "[benchmark_driver] stand-in on '$DATASET', subscribing $SUBSCRIBE, ${WARMUP} s warm-up + ${SECONDS_RUN} s"
/usr/bin/python3 - "$SECONDS_RUN" "$WARMUP" "$SUBSCRIBE" <<'EOF'
import sys
import threading
import time

import rospy
from diagnostic_msgs.msg import DiagnosticArray
from sensor_msgs.msg import CameraInfo, Image

seconds, warmup, subscribe = float(sys.argv[1]), float(sys.argv[2]), sys.argv[3]
lock = threading.Lock()
state = {'status': None, 'rgb': 0}


def on_diag(msg):
    for s in msg.status:
        if s.name.endswith('Kinect device'):
            with lock:
                state['status'] = (s.message, {kv.key: kv.value for kv in s.values})


def on_rgb(_):
    with lock:
        state['rgb'] += 1


rospy.init_node('benchmark_driver', anonymous=True, disable_signals=True)
rospy.Subscriber('/diagnostics', DiagnosticArray, on_diag, queue_size=10)
topics = ['camera/rgb/camera_info', 'camera/depth_registered/camera_info']
rospy.Subscriber(topics[0], CameraInfo, on_rgb, queue_size=5)
rospy.Subscriber(topics[1], CameraInfo, lambda _: None, queue_size=5)
if subscribe == 'images':
    rospy.Subscriber('camera/rgb/image_raw', Image, lambda _: None, queue_size=2, buff_size=1 << 24)
    rospy.Subscriber('camera/depth_registered/image_raw', Image, lambda _: None, queue_size=2, buff_size=1 << 24)


def snapshot():
    with lock:
        return state['status'], state['rgb']


deadline = time.time() + 30.0
while time.time() < deadline and (snapshot()[0] is None or not snapshot()[0][0].startswith('streaming')):
    time.sleep(0.2)
if snapshot()[0] is None or not snapshot()[0][0].startswith('streaming'):
    print('[benchmark_driver] the driver did not start streaming: %s' % (snapshot()[0],))
    sys.exit(1)
time.sleep(warmup)
(_, a), n_a = snapshot()
t_a = time.time()
time.sleep(seconds)
(message, b), n_b = snapshot()
t_b = time.time()


def f(d, key):
    return float(d[key])


pairs = f(b, 'pairs published') - f(a, 'pairs published')
mean = ((f(b, 'cost per pair mean [ms]') * f(b, 'pairs published') -
         f(a, 'cost per pair mean [ms]') * f(a, 'pairs published')) / pairs) if pairs > 0 else float('nan')
dropped = f(b, 'dropped frames') - f(a, 'dropped frames')
unpaired = f(b, 'unpaired frames') - f(a, 'unpaired frames')
gaps = f(b, 'device frame index gaps') - f(a, 'device frame index gaps')
corrupt = f(b, 'corrupt frames') - f(a, 'corrupt frames')
elapsed = t_b - t_a
print('[benchmark_driver] window %.1f s: camera_info received at %.2f Hz; %d pairs published (counted by the '
      'driver, its diagnostics update once a second)' % (elapsed, (n_b - n_a) / elapsed, pairs))
print('[benchmark_driver] driver cost per pair (readFrame of both frames -> publish): mean %.3f ms, max since start '
      '%.3f ms (target <= 2 ms)' % (mean, f(b, 'cost per pair max [ms]')))
print('[benchmark_driver] frames dropped by the driver: %d (unpaired %d, never read %d); corrupt from the device %d '
      '(target: 0 dropped)' % (dropped, unpaired, gaps, corrupt))
EOF
