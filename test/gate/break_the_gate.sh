#!/usr/bin/env bash
# Breaks the test suite on purpose, one way at a time, in a copy of the sources, and shows that the gate of
# `./setup.sh test` (the same setup.sh, run on the tests of the package concerned) exits non-zero for each;
# and that it exits 0 when everything passed.
#
#   test/gate/break_the_gate.sh [WORK_DIR]
#
# WORK_DIR (default: a new temporary folder) receives the copy (WORK_DIR/copy, with its own .ws) and a log per
# case (WORK_DIR/logs). With the shared ccache, a WORK_DIR below the ccache base folder rebuilds from the cache.
# The copy sees the shared data through WORK_DIR/shared (a link), as the repository sees ../shared.
# Exit status 0 when every case gave the expected exit status. Not part of CI: it takes a full build.
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
WORK="${1:-$(mktemp -d)}"
mkdir -p "$WORK"
WORK="$(cd "$WORK" && pwd)"
COPY="$WORK/copy"
LOGS="$WORK/logs"
PY=/usr/bin/python3
export PATH="/usr/bin:/bin:$PATH"

echo "[break] copying the sources to $COPY"
mkdir -p "$COPY" "$LOGS"
# A fresh copy of the sources at every run. The copy's .ws (its build) is kept, and the copied files get the
# time of copying (tar -m): a binary built from a planted file of an earlier run is older than them, so it is
# rebuilt, not run stale.
find "$COPY" -mindepth 1 -maxdepth 1 ! -name .ws -exec rm -rf {} +
tar -C "$ROOT" --exclude=./.ws --exclude=./.git --exclude=./demo_out --exclude=./benchmark_out \
  --exclude=__pycache__ -cf - . | tar -C "$COPY" -m -xf - || { echo "[break] copying failed"; exit 2; }
[ -e "$WORK/shared" ] || { [ -d "$ROOT/../shared" ] && ln -s "$(cd "$ROOT/../shared" && pwd)" "$WORK/shared"; }

# Quick targets that cover every kind of test: a gtest, a pytest and a rostest of two packages.
GTEST=kobuki_bridge_gtest_kobuki_bridge_PacketTest
PYTEST=kinect_vo_pytest_evaluate
ROSTEST_DIR="$COPY/kinect_vo/test/ros"

cases_run=0
cases_wrong=0

# run_case NAME EXPECTED(zero|nonzero) REASON PLANT REVERT TARGET... : plants, runs the gate, reverts, judges.
# A non-zero exit counts only with REASON (an extended regex for the planted fault) in the gate's output.
# CASE_CI=true before it runs the gate with CI=true; every other case runs with CI=false.
run_case() {
  local name=$1 expected=$2 reason=$3 plant=$4 revert=$5
  shift 5
  echo
  echo "=== $name"
  eval "$plant"
  local log="$LOGS/$name.log"
  (cd "$COPY" && env CI="${CASE_CI:-false}" ./setup.sh test "$@") >"$log" 2>&1
  local rc=$?
  eval "$revert"
  grep -E "^\[gate\]|^\[setup\] FAILED|error:|Error [0-9]|^[0-9]+ skipped|^[0-9]+ passed, [0-9]+ failed$" "$log" \
    | grep -v "^make.*Error [0-9]" | tail -n 12 | sed 's/^/    /'
  local verdict=ok
  if [ $rc -ne 0 ] && [ "$expected" = nonzero ] && ! grep -qE "$reason" "$log"; then
    echo "    (exit $rc, but not for the planted reason: no match for '$reason')"
    verdict=WRONG
  fi
  if { [ "$expected" = zero ] && [ $rc -ne 0 ]; } || { [ "$expected" = nonzero ] && [ $rc -eq 0 ]; }; then
    verdict=WRONG
  fi
  [ $verdict = ok ] || cases_wrong=$((cases_wrong + 1))
  cases_run=$((cases_run + 1))
  echo "    -> CI=${CASE_CI:-false} ./setup.sh test $* exited $rc (expected $expected): $verdict   (log: $log)"
}

# run_command_case NAME EXPECTED PATTERN COMMAND...: a case judged on one command instead of ./setup.sh test
# (count_results.py alone, a configure); a non-zero exit counts only with PATTERN (the reason) in its output.
run_command_case() {
  local name=$1 expected=$2 pattern=$3
  shift 3
  echo
  echo "=== $name"
  local log="$LOGS/$name.log"
  "$@" >"$log" 2>&1
  local rc=$?
  grep -E -A1 "^\[gate\]|CMake Error|^[0-9]+ passed, [0-9]+ failed$" "$log" | tail -n 8 | sed 's/^/    /'
  local verdict=ok
  if [ $rc -ne 0 ] && [ "$expected" = nonzero ] && ! grep -qE "$pattern" "$log"; then
    echo "    (exit $rc, but not for the planted reason: no match for '$pattern')"
    verdict=WRONG
  fi
  if { [ "$expected" = zero ] && [ $rc -ne 0 ]; } || { [ "$expected" = nonzero ] && [ $rc -eq 0 ]; }; then
    verdict=WRONG
  fi
  [ $verdict = ok ] || cases_wrong=$((cases_wrong + 1))
  cases_run=$((cases_run + 1))
  echo "    -> exited $rc (expected $expected): $verdict   (log: $log)"
}

# ---- everything passes: the gate exits 0 (also under CI) --------------------------------------------------
run_case clean zero "" : : "$GTEST" "$PYTEST"
CASE_CI=true run_case clean_under_ci zero "" : : "$GTEST" "$PYTEST"

# ---- one failing gtest ---------------------------------------------------------------------------------------
PACKET_TEST="$COPY/kobuki_bridge/test/core/PacketTest.cpp"
run_case failing_gtest nonzero "FAILED: .*PlantedByBreakTheGate" \
  "cp '$PACKET_TEST' '$WORK/PacketTest.cpp.orig'; printf '\nTEST(PlantedByBreakTheGate, Fails) { EXPECT_EQ(1, 2); }\n' >> '$PACKET_TEST'" \
  "cp '$WORK/PacketTest.cpp.orig' '$PACKET_TEST'" \
  "$GTEST"

# ---- a test target that does not build ----------------------------------------------------------------------
run_case gtest_does_not_build nonzero "FAILED: building or starting the tests" \
  "cp '$PACKET_TEST' '$WORK/PacketTest.cpp.orig'; printf '\nTEST(PlantedByBreakTheGate, DoesNotCompile) { undeclared_name = 1; }\n' >> '$PACKET_TEST'" \
  "cp '$WORK/PacketTest.cpp.orig' '$PACKET_TEST'" \
  "$GTEST"

# ---- one failing pytest --------------------------------------------------------------------------------------
PLANTED_PY="$COPY/kinect_vo/test/python/test_planted_by_break_the_gate.py"
run_case failing_pytest nonzero "FAILED: .*test_planted_failure" \
  "printf 'def test_planted_failure():\n    assert 1 == 2\n' > '$PLANTED_PY'" \
  "rm -f '$PLANTED_PY'" \
  "$PYTEST"

# ---- a pytest target that collects nothing ------------------------------------------------------------------
PY_TESTS="$COPY/kinect_vo/test/python"
run_case pytest_collects_nothing nonzero "FAILED: .*no test case in the result file" \
  "mkdir -p '$WORK/python.orig' && mv '$PY_TESTS'/test_*.py '$WORK/python.orig/'" \
  "mv '$WORK/python.orig'/test_*.py '$PY_TESTS/'" \
  "$PYTEST"

# ---- one failing rostest -------------------------------------------------------------------------------------
cat >"$WORK/planted_rostest_check.py" <<'EOF'
#!/usr/bin/env python3
"""Planted by break_the_gate.sh: a rostest node whose only test fails."""
import unittest

import rospy
import rostest


class PlantedFailure(unittest.TestCase):
    def test_planted_failure(self):
        self.assertEqual(1, 2)


if __name__ == "__main__":
    rospy.init_node("planted_rostest_check")
    rostest.rosrun("kinect_vo", "planted_rostest_check", PlantedFailure)
EOF
cat >"$WORK/planted_rostest.test" <<'EOF'
<!-- Planted by break_the_gate.sh: a rostest that fails. -->
<launch>
  <test test-name="planted_by_break_the_gate" pkg="kinect_vo" type="planted_rostest_check.py" time-limit="60"/>
</launch>
EOF
run_case failing_rostest nonzero "FAILED: .*planted" \
  "install -m 755 '$WORK/planted_rostest_check.py' '$ROSTEST_DIR/planted_rostest_check.py'; cp '$WORK/planted_rostest.test' '$ROSTEST_DIR/planted_by_break_the_gate.test'" \
  "rm -f '$ROSTEST_DIR/planted_rostest_check.py' '$ROSTEST_DIR/planted_by_break_the_gate.test'" \
  kinect_vo_rostest_test_ros_planted_by_break_the_gate.test

# ---- a duplicate result name: the two bad_input tests of kinect_vo as they were -------------------------------
BAD_ROS="$COPY/kinect_vo/test/ros/bad_input.test"
BAD_DRIVER="$COPY/kinect_vo/test/driver/driver_bad_input.test"
run_case duplicate_result_name nonzero "FAILED: 2 tests write the same result file .*rosunit-bad_input.xml" \
  "cp '$BAD_ROS' '$WORK/bad_input.test.orig'; cp '$BAD_DRIVER' '$WORK/driver_bad_input.test.orig'; sed -i 's/test-name=\"[a-z_]*\"/test-name=\"bad_input\"/' '$BAD_ROS' '$BAD_DRIVER'" \
  "cp '$WORK/bad_input.test.orig' '$BAD_ROS'; cp '$WORK/driver_bad_input.test.orig' '$BAD_DRIVER'" \
  "$PYTEST"

# ---- an unexpected skip: counted and printed; a failure under CI ---------------------------------------------
PLANTED_SKIP="$COPY/kinect_vo/test/python/test_planted_skip_by_break_the_gate.py"
PLANT_SKIP="printf 'import pytest\n\n\ndef test_planted_skip():\n    pytest.skip(\"planted by break_the_gate.sh\")\n' > '$PLANTED_SKIP'"
run_case unexpected_skip_outside_ci zero "" "$PLANT_SKIP" "rm -f '$PLANTED_SKIP'" "$PYTEST"
CASE_CI=true run_case unexpected_skip_under_ci nonzero "FAILED: .*unexpected skip under CI.*test_planted_skip" "$PLANT_SKIP" "rm -f '$PLANTED_SKIP'" "$PYTEST"

# ---- result files catkin_test_results would skip: the summary script alone ----------------------------------
mkdir -p "$WORK/results_unparsable/pkg" "$WORK/results_empty"
printf '<?xml version="1.0"?>\n<testsuite tests="1"><testcase name="cut' >"$WORK/results_unparsable/pkg/gtest-cut.xml"
run_command_case unparsable_result_file nonzero "unparsable result file" "$PY" "$COPY/test/count_results.py" "$WORK/results_unparsable"
run_command_case no_result_files nonzero "no result files" "$PY" "$COPY/test/count_results.py" "$WORK/results_empty"

# ---- a suite that would vanish: no OpenNI2 under CI is a configure error -------------------------------------
# A fresh configure of the copy's workspace in a folder of its own, with OpenNI2's headers hidden from CMake.
rm -rf "$WORK/configure_without_openni2"
run_command_case no_openni2_under_ci nonzero "OpenNI2 not found .*under CI" \
  cmake -S "$COPY/.ws/src" -B "$WORK/configure_without_openni2" -DCI=ON -DCATKIN_ENABLE_TESTING=ON \
  -DPYTHON_EXECUTABLE=$PY -DCMAKE_IGNORE_PATH=/usr/include/openni2

echo
echo "[break] $cases_run cases, $cases_wrong with an unexpected exit status"
[ $cases_wrong -eq 0 ]
