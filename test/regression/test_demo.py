"""The README's demo: test/run_demo.sh (the sample bag through playback.launch, then kinect_vo_evaluate), run as a
user runs it, and its outputs checked: one pose per frame that reached the estimator, none NaN, the ATE against
the motion capture within a limit, map.bt readable by OctoMap with occupied leaves, and the evaluation report
with its figures. Needs the workspace sourced (roslaunch, kinect_vo_evaluate, the packages on ROS_PACKAGE_PATH)."""
import json
import math
import os
import re
import shutil
import subprocess

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
DEMO = os.path.join(REPO, "test", "run_demo.sh")
BAG_FRAMES = 120  # colour/depth pairs in bags/tum_fr1_rpy_sample.bag
# Measured with the back-end (README): 116 poses at load 2-3 (the synchroniser never releases the bag's last pair),
# ATE 0.0224 m, 3,947 occupied leaves in the map rebuilt from 21 keyframe clouds. Limits: a busy machine may still drop a few frames (10 %), and the ATE of 120
# frames of fr1/rpy may move by a few millimetres with them (limit 0.035 m, the issue-3 target on the 200 frames);
# a map of a room seen from 120 frames has thousands of occupied 0.10 m cells, not a handful.
MIN_POSES = int(0.9 * BAG_FRAMES)
MAX_ATE_M = 0.035
MIN_OCCUPIED_LEAVES = 3000

# Reads map.bt with liboctomap itself (what octovis and every OctoMap user does), prints leaves and occupied leaves.
OCTOMAP_READER = r"""
#include <iostream>
#include <octomap/octomap.h>
int main(int argc, char** argv) {
  octomap::OcTree tree(0.1);
  if (argc < 2 || !tree.readBinary(argv[1])) {
    std::cerr << "cannot read " << (argc > 1 ? argv[1] : "") << "\n";
    return 1;
  }
  std::size_t leaves = 0, occupied = 0;
  for (auto it = tree.begin_leafs(); it != tree.end_leafs(); ++it) {
    ++leaves;
    if (tree.isNodeOccupied(*it)) ++occupied;
  }
  std::cout << tree.getResolution() << " " << leaves << " " << occupied << "\n";
  return 0;
}
"""


def octomap_reader(directory):
    compiler = shutil.which("g++") or shutil.which("c++")
    if compiler is None:
        pytest.fail("no C++ compiler to build the OctoMap reader (build-essential)")
    source, binary = os.path.join(directory, "read_bt.cpp"), os.path.join(directory, "read_bt")
    with open(source, "w") as f:
        f.write(OCTOMAP_READER)
    build = subprocess.run([compiler, "-O1", "-o", binary, source, "-loctomap", "-loctomath"], capture_output=True,
                           text=True, timeout=300)
    assert build.returncode == 0, build.stderr
    return binary


@pytest.fixture(scope="module")
def demo(tmp_path_factory):
    for tool in ("roslaunch", "rospack", "kinect_vo_evaluate"):
        if shutil.which(tool) is None:
            pytest.fail(f"{tool} is not on PATH: source the workspace's devel/setup.bash")
    out = tmp_path_factory.mktemp("demo_out")
    # A quarter of the bag's speed: at full speed a machine with a load average of 12 dropped 65 % of the frames
    # on the bag's clock (40 poses), and this test is about what the demo produces, not how fast (benchmarks).
    env = dict(os.environ, PATH="/usr/bin:" + os.environ.get("PATH", ""), DEMO_RATE="0.25")
    run = subprocess.run(["bash", DEMO, str(out)], capture_output=True, text=True, timeout=600, env=env)
    log = os.path.join(out, "roslaunch.log")
    assert run.returncode == 0, (run.stdout[-2000:], run.stderr[-2000:],
                                 open(log).read()[-3000:] if os.path.exists(log) else "no roslaunch.log")
    return out, run


def test_the_demo_writes_one_finite_pose_per_frame(demo):
    out, _ = demo
    rows = [line.split() for line in open(out / "trajectory.txt") if line.strip() and not line.startswith("#")]
    summary = json.load(open(out / "summary.json"))
    assert MIN_POSES <= len(rows) <= BAG_FRAMES, (len(rows), summary)
    assert all(len(r) == 8 for r in rows)
    assert all(math.isfinite(float(v)) for r in rows for v in r), "NaN or Inf in the trajectory"
    stamps = [float(r[0]) for r in rows]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), "stamps not increasing"
    # One pose per status message: every frame that reached the estimator, none twice, one segment.
    assert summary["status_messages"] == len(rows), summary
    assert summary["segments"] == [0], summary
    assert summary["saved"]["trajectory"]["success"] and summary["saved"]["landmarks"]["success"], summary
    status = open(out / "status.csv").read().splitlines()
    assert len(status) == len(rows) + 1  # header + one row per frame


def test_the_demo_trajectory_is_within_the_ate_limit(demo):
    out, run = demo
    metrics = json.load(open(out / "evaluation" / "metrics.json"))
    rows = sum(1 for line in open(out / "trajectory.txt") if line.strip() and not line.startswith("#"))
    assert metrics["associated_poses"] >= 0.95 * rows, metrics["associated_poses"]
    print(f"demo: {rows} poses, ATE {metrics['ate_rmse_m']:.4f} m, RPE "
          f"{metrics['rpe_per_second_translation_rmse_m_per_s']:.4f} m/s, "
          f"{metrics['rpe_per_second_rotation_rmse_deg_per_s']:.3f} deg/s")
    assert math.isfinite(metrics["ate_rmse_m"]) and metrics["ate_rmse_m"] <= MAX_ATE_M, metrics["ate_rmse_m"]
    assert "ATE RMSE" in run.stdout  # the evaluation's summary reaches the user


def test_the_demo_map_opens_with_octomap_and_has_occupied_leaves(demo, tmp_path):
    out, _ = demo
    if subprocess.run(["rospack", "find", "octomap_sink"], capture_output=True).returncode != 0:
        pytest.fail("octomap_sink is not built: the demo runs without its map")
    assert os.path.getsize(out / "map.bt") > 0
    reader = octomap_reader(str(tmp_path))
    read = subprocess.run([reader, str(out / "map.bt")], capture_output=True, text=True, timeout=120)
    assert read.returncode == 0, read.stderr
    resolution, leaves, occupied = read.stdout.split()
    print(f"demo: map.bt resolution {resolution} m, {leaves} leaves, {occupied} occupied")
    assert float(resolution) > 0 and int(leaves) >= int(occupied)
    assert int(occupied) >= MIN_OCCUPIED_LEAVES, occupied


def test_the_demo_evaluation_report_has_its_figures(demo):
    out, _ = demo
    report = open(out / "evaluation" / "report.md").read()
    metrics = json.load(open(out / "evaluation" / "metrics.json"))
    for key in ("ate_rmse_m", "rpe_per_second_translation_rmse_m_per_s", "rpe_per_second_rotation_rmse_deg_per_s"):
        assert isinstance(metrics[key], float) and math.isfinite(metrics[key]), key
    # The report states the figures of metrics.json, not placeholders.
    assert f"{metrics['ate_rmse_m']:.4f}" in report or f"{metrics['ate_rmse_m']:.5f}" in report, report[:2000]
    assert "trajectory.txt" in report and str(metrics["associated_poses"]) in report
    assert not re.search(r"\b(nan|inf)\b", report, re.IGNORECASE), "NaN in the report"
    pngs = sorted(p.name for p in (out / "evaluation").glob("*.png"))
    assert pngs and all(f"({name})" in report for name in pngs)
