"""kinect_vo_offline on a sequence with broken frames: every bad frame gets a clear reason in frames.csv, the
run goes on to the end, and no pose is NaN. Built from the sample sequence shipped in bags/."""
import csv
import json
import math
import os
import shutil
import subprocess
import sys

import cv2
import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
sys.path.insert(0, os.path.join(REPO, "kinect_vo", "src"))
from kinect_vo_tools import tum  # noqa: E402  (needs the path above)
FRAMES = 30


def runner():
    path = shutil.which("kinect_vo_offline")
    if path is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return path


def read_rows(path):
    """The rows of a trajectory file (t tx ty tz qx qy qz qw)."""
    with open(path) as f:
        return [line.split() for line in f if line.strip() and not line.startswith("#")]


@pytest.fixture
def broken_dataset(tmp_path):
    """The first FRAMES sample frames, with one kind of corruption each at known indices."""
    rows = tum.read_associations(SAMPLE, strict=True)[:FRAMES]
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


def small_dataset(tmp_path, frames=12, name="sample", extra_lines=()):
    """The first `frames` sample frames, with `extra_lines` appended to associations.txt."""
    rows = tum.read_associations(SAMPLE, strict=True)[:frames]
    data = tmp_path / "small"
    (data / "rgb").mkdir(parents=True)
    (data / "depth").mkdir()
    tum.derive_dataset_yaml(SAMPLE, str(data), {"name": name})
    for _, rgb, _, depth in rows:
        shutil.copy(os.path.join(SAMPLE, rgb), data / rgb)
        shutil.copy(os.path.join(SAMPLE, depth), data / depth)
    with open(data / "associations.txt", "w") as f:
        for r in rows:
            f.write(" ".join(r) + "\n")
        for line in extra_lines:
            f.write(line + "\n")
    return data, rows


def test_frames_zero_is_refused_not_a_crash(tmp_path):
    # Before: --frames 0 indexed entries()[-1] (out of bounds) and crashed.
    run = subprocess.run([runner(), "--dataset", SAMPLE, "--out", str(tmp_path / "o"), "--frames", "0"],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 2, run.stderr
    assert "--frames takes a count >= 1" in run.stderr


def test_negative_stamps_and_paths_leaving_the_dataset_are_skipped(tmp_path):
    # Before: a negative stamp reached ros::Time in the player's thread (the manager died) and '..' paths were
    # opened as given. Now both lines are skipped with the reason and the run goes on.
    first = tum.read_associations(SAMPLE, strict=True)[0]
    secret = tmp_path / "secret.png"
    shutil.copy(os.path.join(SAMPLE, first[1]), secret)
    data, rows = small_dataset(tmp_path, extra_lines=(
        "-3.0 %s -3.0 %s" % (first[1], first[3]),
        "9.0 ../secret.png 9.0 %s" % first[3],
        "9.5 %s 9.5 %s" % (str(secret), first[3]),
    ))
    out = tmp_path / "out"
    run = subprocess.run([runner(), "--dataset", str(data), "--out", str(out), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert "skipped 3 malformed lines" in run.stderr, run.stderr
    assert "negative" in run.stderr, run.stderr
    with open(out / "frames.csv") as f:
        assert len(list(csv.DictReader(f))) == len(rows)


def test_control_characters_from_the_dataset_never_reach_a_file(tmp_path):
    # Before: the dataset's name went verbatim into trajectory.txt's header, so a newline in it wrote a line of
    # the dataset author's choosing. YAML's "\n" escape puts a real newline into the name.
    data, rows = small_dataset(tmp_path, frames=5, name='"evil\\n0 1 2 3 4 5 6 7\\r\\x1b[2J"')
    out = tmp_path / "out"
    run = subprocess.run([runner(), "--dataset", str(data), "--out", str(out), "--quiet"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    with open(out / "trajectory.txt", "rb") as f:
        text = f.read()
    header = text.split(b"\n")[0]
    assert header.startswith(b"# kinect_vo") and b"evil0 1 2 3 4 5 6 7" in header, header
    assert b"\r" not in text and b"\x1b" not in text
    assert len(read_rows(out / "trajectory.txt")) == len(rows)  # no extra pose line
    with open(out / "summary.json") as f:
        summary = json.load(f)
    assert "\n" not in summary["dataset"] and "\x1b" not in summary["dataset"]


def test_a_stage_that_fails_keeps_the_outputs_and_exits_3(tmp_path):
    # Before: an exception in a stage thread ended the process and every output was lost. Now the run stops,
    # writes the frames before the failure, and exits 3 with the reason (here an injected failure at frame 8).
    data, rows = small_dataset(tmp_path, frames=20)
    for stage in ("motion", "map"):
        out = tmp_path / ("out_" + stage)
        run = subprocess.run([runner(), "--dataset", str(data), "--out", str(out), "--quiet",
                              "--inject-failure", "%s:8" % stage], capture_output=True, text=True, timeout=300)
        assert run.returncode == 3, (stage, run.returncode, run.stderr)
        assert "%s stage failed: injected failure at frame 8" % stage in run.stderr, run.stderr
        with open(out / "summary.json") as f:
            summary = json.load(f)
        assert "injected failure at frame 8" in summary["error"]
        poses = read_rows(out / "trajectory.txt")
        with open(out / "frames.csv") as f:
            frames = list(csv.DictReader(f))
        assert len(frames) == len(rows)
        if stage == "motion":
            assert len(poses) == 8  # frames 0..7 had their pose before the failure
            assert all(f["state"] == "STOPPED" for f in frames[8:]), [f["state"] for f in frames]
        else:
            assert len(poses) >= 9  # the motion stage got at least as far as the map stage
        assert (out / "rss.csv").exists()
    # --sequential: the same failure in the caller's thread.
    out = tmp_path / "out_sequential"
    run = subprocess.run([runner(), "--dataset", str(data), "--out", str(out), "--quiet", "--sequential",
                          "--inject-failure", "motion:5"], capture_output=True, text=True, timeout=300)
    assert run.returncode == 3, run.stderr
    assert len(read_rows(out / "trajectory.txt")) == 5
