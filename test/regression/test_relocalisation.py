"""After a long loss the estimator relocalises against its landmark map when the camera sees a mapped place
again: frames 0-100 of fr1/rpy, 1 s of corrupted frames (no depth), then frames 0-50 again. Expects the
recovery within 10 frames, at the pose it had for the same view in the first pass. Two kinds of corruption: no
depth (the camera sees nothing it can measure) and black colour with valid depth (no features)."""
import csv
import math
import os
import shutil
import subprocess

import cv2
import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
SOURCE = os.path.join(os.path.dirname(REPO), "shared", "data", "tum_fr1_rpy_a")
FIRST_PASS, CORRUPTED, SECOND_PASS = 101, 30, 51


def runner():
    path = shutil.which("kinect_vo_offline")
    if path is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return path


def quaternion_angle_deg(a, b):
    dot = abs(float(np.dot(a, b)) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.degrees(2.0 * math.acos(min(1.0, dot)))


@pytest.mark.parametrize("corruption", ["no_depth", "black_colour"])
def test_relocalises_within_10_frames_at_the_known_pose(tmp_path, corruption):
    if not os.path.isdir(SOURCE):
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI: {SOURCE} missing")
        pytest.skip(f"{SOURCE} not present")
    rows = [line.split() for line in open(os.path.join(SOURCE, "associations.txt")) if not line.startswith("#")]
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
    with open(data / "associations.txt", "w") as f:
        for i, (rgb, depth) in enumerate(sequence):  # time keeps running forward through the revisit
            f.write(f"{i / 30.0:.6f} {rgb} {i / 30.0:.6f} {depth}\n")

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
    for k in range(recovered[0] - revisit, SECOND_PASS):
        first, again = np.array(poses[k]), np.array(poses[revisit + k])
        assert np.linalg.norm(first[1:4] - again[1:4]) < 0.05, k  # same view, same place within 5 cm
        assert quaternion_angle_deg(first[4:8], again[4:8]) < 3.0, k
