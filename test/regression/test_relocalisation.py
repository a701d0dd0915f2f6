"""After a long loss the estimator relocalises against its landmark map when the camera sees a mapped place
again: frames 0-100 of fr1/rpy, 1 s of corrupted frames (no depth), then frames 0-50 again. Expects the
recovery within 10 frames, at the pose where the motion capture puts the camera for that view (not only where
the first pass put it: a first pass that was wrong and a revisit that repeats it would agree with each other).
Two kinds of corruption: no depth (the camera sees nothing it can measure) and black colour with valid depth
(no features)."""
import csv
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
SOURCE = os.path.join(os.path.dirname(REPO), "shared", "data", "tum_fr1_rpy_a")
FIRST_PASS, CORRUPTED, SECOND_PASS = 101, 30, 51
sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
from kinect_vo_tools import trajectory_metrics as tm  # noqa: E402
from kinect_vo_tools import tum  # noqa: E402

# Against the motion capture. One rigid transform takes the estimate's world (its first camera) to the motion
# capture's, fitted on the first pass only (orientation: the rotation closest to every pose's; position: the mean
# offset; a position-only fit leaves orientation free on a camera that mostly turns in place), so the revisit is
# judged by the truth and not by a fit to itself. Measured: the first pass is up to 54.6 mm / 2.20 deg from the
# motion capture over frames 0-50, the relocalised revisit 54.7 mm / 2.20 deg (and 23.5 mm / 0.98 deg from the
# first pass). The revisit must be as close to the truth as the first pass was (+10 mm, +0.5 deg) and within an
# absolute bound (measured + 25 %).
MAX_REVISIT_ERROR_M, MAX_REVISIT_ERROR_DEG = 0.070, 3.0
MARGIN_OVER_FIRST_PASS_M, MARGIN_OVER_FIRST_PASS_DEG = 0.010, 0.5

def runner():
    path = shutil.which("kinect_vo_offline")
    if path is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return path


@pytest.mark.parametrize("corruption", ["no_depth", "black_colour"])
def test_relocalises_within_10_frames_at_the_known_pose(tmp_path, corruption):
    if not os.path.isdir(SOURCE):
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI: {SOURCE} missing")
        pytest.skip(f"{SOURCE} not present")
    rows = tum.read_associations(SOURCE, strict=True)
    data = tmp_path / "data"
    (data / "depth").mkdir(parents=True)
    os.symlink(os.path.join(SOURCE, "rgb"), data / "rgb")
    shutil.copy(os.path.join(SOURCE, "dataset.yaml"), data / "dataset.yaml")
    cv2.imwrite(str(data / "depth" / "none.png"), np.zeros((480, 640), np.uint16))
    cv2.imwrite(str(data / "depth" / "black.png"), np.zeros((480, 640, 3), np.uint8))  # beside, as rgb/ is a link
    for r in rows[:FIRST_PASS + 1]:
        os.symlink(os.path.join(SOURCE, r[3]), data / r[3])
    sequence = [(r[1], r[3]) for r in rows[:FIRST_PASS]]
    bad = {"no_depth": (rows[FIRST_PASS][1], "depth/none.png"), "black_colour": ("depth/black.png", rows[FIRST_PASS][3])}
    sequence += [bad[corruption]] * CORRUPTED
    sequence += [(r[1], r[3]) for r in rows[:SECOND_PASS]]
    # Time keeps running forward through the revisit.
    tum.write_associations(str(data), [(f"{i / 30.0:.6f}", rgb, f"{i / 30.0:.6f}", depth)
                                       for i, (rgb, depth) in enumerate(sequence)], header="")

    out = tmp_path / "out"
    run = subprocess.run([runner(), "--dataset", str(data), "--out", str(out), "--quiet"], capture_output=True,
                         text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    with open(out / "frames.csv") as f:
        states = [r["state"] for r in csv.DictReader(f)]
    corrupted = states[FIRST_PASS:FIRST_PASS + CORRUPTED]
    assert all(s == "LOST" for s in corrupted), corrupted  # no pose from frames without depth or features
    revisit = FIRST_PASS + CORRUPTED
    recovered = [i for i in range(revisit, revisit + 10) if states[i] == "RECOVERED"]
    assert recovered, states[revisit:revisit + 10]
    assert all(s in ("TRACKING", "STATIC") for s in states[recovered[0] + 1:])

    poses = [list(map(float, line.split())) for line in open(out / "trajectory.txt") if not line.startswith("#")]
    assert len(poses) == len(sequence)
    estimate = tm.poses_from_positions_quaternions(np.array([p[1:4] for p in poses]),
                                                   np.array([p[4:8] for p in poses]))
    truth = groundtruth_at([float(r[0]) for r in rows[:FIRST_PASS]])
    alignment = fit_world(truth, estimate[:FIRST_PASS])
    first_errors = [pose_error(truth[k], alignment @ estimate[k]) for k in range(SECOND_PASS)]
    revisit_errors = [(k, pose_error(truth[k], alignment @ estimate[revisit + k]))
                      for k in range(recovered[0] - revisit, SECOND_PASS)]
    first_m, first_deg = max(e[0] for e in first_errors), max(e[1] for e in first_errors)
    print("first pass against the motion capture, max %.1f mm / %.2f deg; revisit max %.1f mm / %.2f deg" % (
        1000 * first_m, first_deg, 1000 * max(e[0] for _, e in revisit_errors), max(e[1] for _, e in revisit_errors)))
    for k, (metres, degrees) in revisit_errors:
        # Where the camera really is: as close as the first pass came to it, and within the absolute bound.
        assert metres < min(MAX_REVISIT_ERROR_M, first_m + MARGIN_OVER_FIRST_PASS_M), (k, metres, first_m)
        assert degrees < min(MAX_REVISIT_ERROR_DEG, first_deg + MARGIN_OVER_FIRST_PASS_DEG), (k, degrees, first_deg)


def fit_world(truth, estimate):
    """The rigid transform (4x4) from the estimate's world to the truth's that best matches the poses: rotation
    from the SVD of sum(R_truth R_estimate^T), translation the mean offset after it."""
    u, _, vt = np.linalg.svd(np.einsum("nij,nkj->ik", truth[:, :3, :3], estimate[:, :3, :3]))
    rotation = u @ np.diag([1.0, 1.0, np.linalg.det(u @ vt)]) @ vt
    alignment = np.eye(4)
    alignment[:3, :3] = rotation
    alignment[:3, 3] = np.mean(truth[:, :3, 3] - estimate[:, :3, 3] @ rotation.T, axis=0)
    return alignment

def groundtruth_at(stamps):
    """Motion-capture poses (4x4) at the source frames' colour stamps (nearest within 20 ms)."""
    gt = tm.load_tum_trajectory(os.path.join(SOURCE, "groundtruth.txt"))
    gt_index, query_index = tm.associate_nearest(gt.stamps_s, np.array(stamps), tm.DEFAULT_MAX_DT_S)
    assert len(query_index) == len(stamps), "frames without motion capture"
    return gt.poses()[gt_index]


def pose_error(truth, estimate):
    """Position [m] and rotation [deg] between two poses."""
    delta = np.linalg.inv(truth) @ estimate
    return float(np.linalg.norm(truth[:3, 3] - estimate[:3, 3])), float(tm.rotation_angles_deg(delta[None, :3, :3])[0])
