#!/bin/bash
# The full fault-injection run: the corpus from every frame of the real sequence through the core
# (kinect_vo_offline, 200 frames per kind of ../shared/data/tum_fr1_rpy_a, or the 60 of the sample in bags/) and
# through the nodelet graph (rostest, 60 frames per kind of the sample), then the 2-minute static-drift run.
# Prints the tables; exits non-zero when any part breaks its limits (fault_report.LIMITS) or reports a problem.
#   source <ws>/devel/setup.bash && test/fault_injection/run_fault_injection.sh [OUT_DIR]
set -u
set -o pipefail  # a failing run must fail the script, not the `tee` behind it
here="$(cd "$(dirname "$0")" && pwd)"
out="${1:-$(mktemp -d -t fault_injection.XXXXXX)}"
mkdir -p "$out"
export PATH="/usr/bin:$PATH"  # catkin and rospy need Debian's python3
status=0
echo "== core (kinect_vo_offline) =="
/usr/bin/python3 "$here/run_fault_injection.py" --json "$out/core.json" | tee "$out/core.md" || status=1
echo "== nodelet graph (rostest) =="
rostest kinect_vo_bringup fault_injection.test frames:=60 table_out:="$out/graph.md" > "$out/rostest.log" 2>&1 \
  || status=1
grep -E "RESULT|TESTS|FAILURES|ERRORS" "$out/rostest.log"
cat "$out/graph.md" 2>/dev/null || echo "no table from the rostest: see $out/rostest.log"
echo "== static drift, 2 minutes =="
/usr/bin/python3 "$here/static_drift.py" | tee "$out/static_drift.md" || status=1
echo "outputs in $out"
exit $status
