"""The one sim_rotation.test failure (a loaded host: 19.5 deg heading error for one turn), replayed through
kinect_vo_offline without timing: the short rotation scenario (render_scenario.py, cached like the rostests' in
<tempdir>/kinect_vo_sim_cache/) from frame 150, i.e. the end of the still lead-in, the turn and the lead-out.

- Frames dropped in bursts at the start of the turn (36 frames, as many as that run lost): the VO and its
  static gate keep the heading (the gate compares with the held pose, so a large step after a burst is motion).
- The same frames with colour paired to the depth of a neighbouring frame (up to 4 frames away, half the frames),
  as the Kinect driver paired them when it went by host arrival time and a loaded host held up one stream: the
  heading goes wrong by degrees. The driver now pairs by the frames' device timestamps (gtests
  FramePairer.*UnderLoad*); the live check of every pair is in sim_check.py (sim_rotation_loaded.test).
Needs kinect_vo_offline on PATH (source the workspace's devel/setup.bash).
"""
import csv
import json
import math
import os
import random
import shutil
import subprocess
import sys
import tempfile

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "kinect_vo", "src"))
import render_scenario  # noqa: E402
import sim_evaluate  # noqa: E402
from kinect_vo_tools import trajectory_metrics as tm  # noqa: E402
from kinect_vo_tools import tum  # noqa: E402

FIRST_FRAME = 150
# 36 frames in bursts of 6 over the first 2 s of the turn (it starts at frame 180), as a loaded host drops them.
DROPPED = {k for start in (180, 190, 200, 212, 225, 240) for k in range(start, start + 6)}
TURN_FROM, TURN_TO = 180, 316  # frames [first moving, first still again]
MAX_HEADING_ERROR_DEG = 2.0  # sim_rotation.test's limit per turn


@pytest.fixture(scope="module")
def scenario():
    cache = os.path.join(tempfile.gettempdir(), "kinect_vo_sim_cache", "rotation_short")
    render_scenario.write_tum(cache, "rotation", True, seed=1, log=lambda m: None)
    return cache


def runner():
    path = shutil.which("kinect_vo_offline")
    if path is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    return path


def replay(scenario, out, pairs):
    """kinect_vo_offline over the (colour frame, depth frame) pairs; returns (heading error [deg], states by
    frame)."""
    rows = tum.read_associations(scenario, strict=True)
    data = os.path.join(out, "data")
    os.makedirs(data)
    for name in ("rgb", "depth", "dataset.yaml"):
        os.symlink(os.path.join(scenario, name), os.path.join(data, name))
    tum.write_associations(data, [rows[colour][:2] + rows[depth][2:] for colour, depth in pairs], header="")
    result = os.path.join(out, "result")
    # The VO alone: the pairing is the VO's input, and the back-end's loops would hide a heading error it causes.
    proc = subprocess.run([runner(), "--dataset", data, "--out", result, "--quiet", "--backend", "off"],
                          capture_output=True,
                          text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-2000:]
    with open(os.path.join(result, "frames.csv")) as f:
        states = {round(float(r["stamp"]) * 30.0): r["state"] for r in csv.DictReader(f)}
    est = sim_evaluate.load(os.path.join(result, "trajectory.txt"))
    truth = sim_evaluate.load(os.path.join(scenario, "base_groundtruth.txt"))
    base = est.poses() @ np.linalg.inv(sim_evaluate.MOUNT)
    turned_est = sim_evaluate.yaw(np.linalg.inv(base[0]) @ base)
    truth_at = sim_evaluate.interpolate_base(truth, est.stamps_s)
    turned_true = sim_evaluate.yaw(np.linalg.inv(truth_at[0]) @ truth_at)
    assert abs(math.degrees(turned_true[-1])) == pytest.approx(360.0, abs=0.5)
    return math.degrees(abs(turned_est[-1] - turned_true[-1])), states


def frames(scenario):
    with open(os.path.join(scenario, "scenario.json")) as f:
        return range(FIRST_FRAME, int(json.load(f)["frames"]))


def test_dropped_frames_at_the_start_of_the_turn_keep_the_heading(scenario, tmp_path):
    kept = [k for k in frames(scenario) if k not in DROPPED]
    error, states = replay(scenario, str(tmp_path), [(k, k) for k in kept])
    assert error < MAX_HEADING_ERROR_DEG, f"heading error {error:.2f} deg with 36 frames dropped"
    # The gate holds still frames and lets the turn through: the first frame after each burst is motion.
    moving = [k for k in kept if TURN_FROM + 3 <= k < TURN_TO - 3]
    assert all(states[k] != "STATIC" for k in moving), [k for k in moving if states[k] == "STATIC"]
    still = [k for k in kept if k < TURN_FROM or k > TURN_TO + 1]
    assert sum(states[k] == "STATIC" for k in still) >= len(still) - 3


def test_colour_paired_with_a_neighbouring_depth_frame_turns_the_heading(scenario, tmp_path):
    """Proves the replay catches the failure: the old driver's pairs under load (fixed pattern) fail the limit."""
    rng = random.Random(1)
    pairs = []
    last = frames(scenario)[-1]
    for k in frames(scenario):
        if k > FIRST_FRAME and rng.random() > 0.5:
            continue  # the VO keeps up with about half the frames on a loaded host
        shift = rng.randint(-4, 4) if TURN_FROM <= k < TURN_TO and rng.random() < 0.5 else 0
        pairs.append((k, min(last, max(0, k + shift))))
    assert sum(c != d for c, d in pairs) >= 10
    error, _ = replay(scenario, str(tmp_path), pairs)
    assert error > MAX_HEADING_ERROR_DEG, f"heading error {error:.2f} deg: mispaired frames no longer hurt?"
