"""kinect_vo_offline on a sequence with broken frames: every bad frame gets a clear reason in frames.csv, the
run goes on to the end, and no pose is NaN. Built from the sample sequence shipped in bags/."""
import csv
import math
import os
import shutil
import subprocess

import cv2
import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
FRAMES = 30


def runner():
    path = shutil.which("kinect_vo_offline")
    if path is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return path


def read_rows(path):
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]


@pytest.fixture
def broken_dataset(tmp_path):
    """The first FRAMES sample frames, with one kind of corruption each at known indices."""
    rows = read_rows(os.path.join(SAMPLE, "associations.txt"))[:FRAMES]
    data = tmp_path / "data"
    (data / "rgb").mkdir(parents=True)
    (data / "depth").mkdir()
    shutil.copy(os.path.join(SAMPLE, "dataset.yaml"), data / "dataset.yaml")
    for _, rgb, _, depth in rows:
        shutil.copy(os.path.join(SAMPLE, rgb), data / rgb)
        shutil.copy(os.path.join(SAMPLE, depth), data / depth)
    broken = {}

    def depth_of(i):
        return str(data / rows[i][3])

    os.remove(data / rows[3][1])                                   # missing colour file
    broken[3] = "missing"
    with open(depth_of(5), "r+b") as f:                            # truncated depth PNG
        f.truncate(2000)
    broken[5] = "cannot decode"
    cv2.imwrite(depth_of(7), np.full((480, 640), 40, np.uint8))    # 8-bit depth
    broken[7] = "8-bit"
    cv2.imwrite(depth_of(9), np.zeros((480, 640), np.uint16))      # all-invalid depth
    broken[9] = "no valid depth"
    few = np.zeros((480, 640), np.uint16)                          # the thesis's corrupted frame
    few[200:204] = cv2.imread(depth_of(11), cv2.IMREAD_ANYDEPTH)[200:204]
    cv2.imwrite(depth_of(11), few)
    broken[11] = None  # LOST or tracked on four rows: either is defined, NaN is not
    cv2.imwrite(depth_of(13), np.full((240, 320), 5000, np.uint16))  # depth smaller than colour
    broken[13] = "differ in size"
    with open(data / "associations.txt", "w") as f:
        f.write("# t_rgb rgb t_depth depth\n")
        for i, r in enumerate(rows):
            f.write(" ".join(r) + "\n")
            if i == 15:
                f.write("garbage line\n")
    return data, broken


def test_broken_frames_are_recorded_and_the_run_continues(broken_dataset, tmp_path):
    data, broken = broken_dataset
    out = tmp_path / "out"
    run = subprocess.run([runner(), "--dataset", str(data), "--out", str(out), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "malformed" in run.stderr  # the garbage line is reported, not silently dropped

    with open(out / "frames.csv") as f:
        frames = list(csv.DictReader(f))
    assert len(frames) == FRAMES
    for index, needle in broken.items():
        row = frames[index]
        assert row["state"] in ("SKIPPED", "LOST", "REJECTED", "TRACKING", "RECOVERED", "STATIC"), row
        if needle is not None:
            assert row["state"] in ("SKIPPED", "LOST", "REJECTED"), row
            assert needle in row["reason"], row
    unreadable = sum(1 for r in frames if r["state"] == "SKIPPED")
    assert unreadable == 3  # missing, truncated, 8-bit

    poses = read_rows(out / "trajectory.txt")
    assert len(poses) == FRAMES - unreadable  # one line for every frame that could be read
    for pose in poses:
        assert all(math.isfinite(float(v)) for v in pose)
    # The frames after the last corruption are tracked again.
    assert frames[-1]["state"] in ("TRACKING", "STATIC")


def test_unusable_arguments_exit_2_with_a_message(tmp_path):
    for args, needle in (([], "required"), (["--dataset", str(tmp_path), "--out", str(tmp_path / "o")], "dataset.yaml"),
                         (["--dataset", SAMPLE, "--out", "/proc/forbidden/out"], "cannot create"),
                         (["--dataset", SAMPLE, "--out", str(tmp_path / "o"), "--preset", "nosuch"], "unknown preset"),
                         (["--dataset", SAMPLE, "--out", str(tmp_path / "o"), "--seed", "x"], "number")):
        run = subprocess.run([runner(), *args], capture_output=True, text=True, timeout=60)
        assert run.returncode == 2, args
        assert needle in run.stderr, (args, run.stderr)
