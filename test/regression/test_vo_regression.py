"""Accuracy regression of the visual odometry on real Kinect v1 sequences (read from ../shared/data beside the
repository; skipped where that is absent). Each limit is the value measured when it was set plus at most 20 %,
so a change that makes tracking worse fails here. Outputs go to a temporary directory.
"""
import json
import os
import shutil
import subprocess
import sys
import tempfile

import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
from kinect_vo_tools import tum  # noqa: E402  (needs the path above)
SHARED_DATA = os.path.join(os.path.dirname(REPO), "shared", "data")

# (sequence, configuration, depth registration) -> measured (ATE RMSE [m], RPE translation [m/s], RPE rotation
# [deg/s]) with the default RANSAC seed when the limit was set. "off" treats 7-Scenes' unregistered depth as
# registered, as the literal method's reference figures were measured.
MEASURED = {
    ("tum_fr1_rpy_a", "thesis", "auto"): (0.0500, 0.0750, 2.577),
    ("tum_fr1_rpy_a", "default", "auto"): (0.0254, 0.0424, 2.216),
    ("7scenes_redkitchen_a", "thesis", "off"): (0.0660, 0.0521, 1.798),
    ("7scenes_redkitchen_a", "thesis", "auto"): (0.0259, 0.0284, 1.122),
    ("7scenes_redkitchen_a", "default", "auto"): (0.0259, 0.0272, 1.253),
}
MARGIN = 1.20


def tool(name):
    path = shutil.which(name)
    if path is None:
        pytest.fail(f"{name} is not on PATH: source the workspace's devel/setup.bash")
    return path


@pytest.mark.parametrize("sequence,config,registration", sorted(MEASURED))
def test_accuracy_within_regression_limits(sequence, config, registration):
    dataset = os.path.join(SHARED_DATA, sequence)
    if not os.path.isdir(dataset):
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI: {dataset} missing")  # never a silent skip in CI
        pytest.skip(f"{dataset} not present")
    with tempfile.TemporaryDirectory(prefix="kinect_vo_regression_") as out:
        run = subprocess.run([tool("kinect_vo_offline"), "--dataset", dataset, "--out", out, "--preset", config,
                              "--registration", registration, "--quiet"], capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, run.stderr
        with open(os.path.join(out, "summary.json")) as f:
            summary = json.load(f)
        frames = len(tum.read_associations(dataset))  # the frames the runner reads, by the same rules
        # Every frame accounted for: one pose per readable frame, none lost on these sequences.
        assert summary["frames_in"] == frames
        assert summary["poses_written"] == frames
        assert summary["frames_lost"] == 0 and summary["frames_rejected"] == 0

        evaluation = os.path.join(out, "evaluation")
        ev = subprocess.run(["/usr/bin/python3", tool("kinect_vo_evaluate"), os.path.join(dataset, "groundtruth.txt"),
                             os.path.join(out, "trajectory.txt"), "--out", evaluation, "--no-plots"],
                            capture_output=True, text=True, timeout=300)
        assert ev.returncode == 0, ev.stderr
        with open(os.path.join(evaluation, "metrics.json")) as f:
            metrics = json.load(f)
    ate, rpe_t, rpe_r = MEASURED[(sequence, config, registration)]
    got = (metrics["ate_rmse_m"], metrics["rpe_per_second_translation_rmse_m_per_s"],
           metrics["rpe_per_second_rotation_rmse_deg_per_s"])
    print(f"{sequence} {config}: ATE {got[0]:.4f} m, RPE {got[1]:.4f} m/s {got[2]:.3f} deg/s")
    assert got[0] <= ate * MARGIN, f"ATE RMSE {got[0]:.4f} m above {ate * MARGIN:.4f}"
    assert got[1] <= rpe_t * MARGIN, f"RPE {got[1]:.4f} m/s above {rpe_t * MARGIN:.4f}"
    assert got[2] <= rpe_r * MARGIN, f"RPE {got[2]:.3f} deg/s above {rpe_r * MARGIN:.3f}"
