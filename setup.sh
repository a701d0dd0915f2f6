#!/usr/bin/env bash
# One entry point for a fresh Debian 12 machine: installs the Debian packages this project uses,
# assembles a catkin workspace beside the sources, builds, and runs the demo or the tests.
#
#   ./setup.sh install   install Debian packages only (idempotent; through sudo when not root)
#   ./setup.sh build     install + build (catkin_make in .ws/)
#   ./setup.sh demo      install + build + run the main job on the sample data in bags/
#   ./setup.sh test      install + build + run every test, exit non-zero on any failure
#   ./setup.sh test NAME...   the same gate on part of the suite: NAME is a package (kinect_vo) or one of its
#                        test targets as `make help` in .ws/build lists them without run_tests_
#                        (kinect_vo_pytest_evaluate)
# With CI=true in the environment a test that cannot be built or registered is a configure error, and an
# unexpected skip (not in test/gate/expected_skips.txt) is a failure.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
WS="${KINECT_VO_WS:-$ROOT/.ws}"
# catkin and rospy need Debian's interpreter, not whatever python3 comes first on PATH.
export PATH="/usr/bin:/bin:$PATH"
PY=/usr/bin/python3
# Handed to CMake as -DCI at every configure, so the cache follows the environment of the current run.
case "${CI:-}" in true|TRUE|True|1|yes|on|ON) CI_FLAG=ON ;; *) CI_FLAG=OFF ;; esac

DEB_PACKAGES=(
  # build tools and ROS 1 from Debian
  build-essential cmake catkin ros-base-dev python3-rostest python3-rosbag python3-roslaunch
  python3-rosnode python3-rostopic rosbash python3-catkin-pkg python3-empy
  libnodeletlib-dev libtf2-ros-dev libtf2-eigen-dev libtf2-geometry-msgs-dev
  libcv-bridge-dev libimage-transport-dev libmessage-filters-dev libpcl-conversions-dev
  libdiagnostic-updater-dev libcamera-info-manager-dev ros-robot-state-publisher
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure rviz
  # libraries of the core
  libopencv-dev libopencv-contrib-dev libeigen3-dev libpcl-dev liboctomap-dev octovis
  libopenni2-dev liburdfdom-dev libceres-dev libyaml-cpp-dev libgtest-dev googletest
  # python tools: evaluation, plots, bag conversion, tests
  python3-numpy python3-matplotlib python3-yaml python3-pytest python3-opencv
  # python message modules the rostests use
  python3-actionlib python3-nav-msgs python3-sensor-msgs python3-diagnostic-msgs python3-std-srvs python3-tf2-msgs
  python3-geometry-msgs python3-visualization-msgs
  # checking what a user sees, fuzzing
  xvfb imagemagick clang libclang-rt-14-dev clang-format
)

as_root() { if [ "$(id -u)" -eq 0 ]; then "$@"; else sudo "$@"; fi; }

install_packages() {
  local missing=()
  for p in "${DEB_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
  done
  if [ ${#missing[@]} -eq 0 ]; then echo "[setup] all Debian packages present"; return; fi
  echo "[setup] installing ${#missing[@]} Debian packages: ${missing[*]}"
  as_root apt-get update -qq
  DEBIAN_FRONTEND=noninteractive as_root apt-get install -y -qq --no-install-recommends "${missing[@]}"
}

# catkin stops descending at the first package.xml, and the repository root is itself a package
# (kinect_vo_bringup), so the workspace's src/ holds one symlink per package.
assemble_workspace() {
  mkdir -p "$WS/src"
  ln -sfn "$ROOT" "$WS/src/kinect_vo_bringup"
  for pkg in kinect_vo kinect_vo_msgs kobuki_bridge octomap_sink; do
    [ -f "$ROOT/$pkg/package.xml" ] && ln -sfn "$ROOT/$pkg" "$WS/src/$pkg"
  done
  return 0
}

build() {
  assemble_workspace
  # ROS's setup files read unset variables, so they run without -u.
  set +u; source /opt/ros/*/setup.bash 2>/dev/null || true; set -u
  (cd "$WS" && catkin_make -DCMAKE_BUILD_TYPE=Release -DPYTHON_EXECUTABLE=$PY -DCATKIN_ENABLE_TESTING=ON -DCI=$CI_FLAG -j"$(nproc)")
}

source_ws() { set +u; source "$WS/devel/setup.bash"; set -u; }

# The one gate: every check adds to the failures that test/count_results.py prints in its last line,
# 'N passed, N failed', and its exit status is the exit status of `./setup.sh test`.
run_tests() {
  source_ws
  local targets=(run_tests)
  [ $# -gt 0 ] && targets=("${@/#/run_tests_}")
  rm -rf "$WS/build/test_results"
  local extra_failures=0
  set +e
  local ci_arg=()
  [ "$CI_FLAG" = ON ] && ci_arg=(--ci)
  # Two tests writing one result file: one result overwrites the other, so a failure can vanish.
  "$PY" "$ROOT/test/gate/check_result_names.py" "$WS/build" --source-root "$ROOT" "${ci_arg[@]}" ||
    extra_failures=$((extra_failures + 1))
  # catkin_make run_tests exits 0 when tests fail (the result files say so), but non-zero when a test
  # target does not build: that is a failure too, not "0 tests". The test binaries are built on every core;
  # the tests then run one at a time, so no timing-sensitive test (rates, the simulated robot, 30 Hz
  # playback) shares the two cores with another test.
  (cd "$WS" && catkin_make tests -j"$(nproc)" -DPYTHON_EXECUTABLE=$PY -DCI=$CI_FLAG) &&
    (cd "$WS" && catkin_make "${targets[@]}" -j1 -DPYTHON_EXECUTABLE=$PY -DCI=$CI_FLAG)
  local build_rc=$?
  if [ $build_rc -ne 0 ]; then
    echo "[setup] FAILED: building or starting the tests failed (catkin_make ${targets[*]} exit $build_rc)"
    extra_failures=$((extra_failures + 1))
  fi
  "$PY" "$ROOT/test/count_results.py" "$WS/build/test_results" --extra-failures "$extra_failures" "${ci_arg[@]}"
  local rc=$?
  set -e
  return $rc
}

run_demo() {
  source_ws
  "$ROOT/test/run_demo.sh" "${DEMO_OUT:-$ROOT/demo_out}"
}

cmd="${1:-build}"
case "$cmd" in
  install) install_packages ;;
  build) install_packages; build ;;
  demo) install_packages; build; run_demo ;;
  test) install_packages; build; shift; run_tests "$@" ;;
  *) echo "usage: $0 install|build|demo|test [package|test target ...]" >&2; exit 2 ;;
esac
