"""kinect_vo_offline with the back-end (--backend on) on the sample sequence shipped in bags/: the outputs are there
and agree with each other and with VO alone. trajectory_vo.txt is the --backend off trajectory.txt (the back-end
never changes the VO), the corrected trajectory.txt equals it while no loop is accepted, keyframes.txt, loops.csv,
pose_graph.g2o and pose_graph_landmarks.txt describe the same graph as summary.json, --sequential runs are
deterministic, and the staged run (the back-end on its own thread) leaves the VO's trajectory as it is."""
import csv
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.realpath(__file__))))
SAMPLE = os.path.join(REPO, "bags", "tum_fr1_rpy_sample")
FRAMES = 60  # the whole sample: 2 s of fr1/rpy


def run(out, *args):
    exe = shutil.which("kinect_vo_offline")
    if exe is None:
        pytest.fail("kinect_vo_offline is not on PATH: source the workspace's devel/setup.bash")
    subprocess.run([exe, "--dataset", SAMPLE, "--out", str(out), "--frames", str(FRAMES), "--quiet", "--seed", "1",
                    *args], check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        return json.load(f)


def poses(path):
    """TUM file -> (stamps, N x 7 array tx ty tz qx qy qz qw)."""
    rows = [line.split() for line in open(path) if line.strip() and not line.startswith("#")]
    data = np.array([[float(v) for v in r] for r in rows])
    return data[:, 0], data[:, 1:8]


def same_poses(a, b, position_tol, quaternion_tol):
    assert a.shape == b.shape
    assert np.abs(a[:, :3] - b[:, :3]).max() <= position_tol
    # q and -q are one rotation.
    dots = np.abs(np.sum(a[:, 3:] * b[:, 3:], axis=1))
    assert (1.0 - dots).max() <= quaternion_tol


def loops(out):
    with open(os.path.join(out, "loops.csv"), newline="") as f:
        return list(csv.DictReader(f))


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    root = tmp_path_factory.mktemp("backend")
    # Loops need candidates older than loop_min_age_s and a place seen again: this run plays the sample twice
    # (--loops 2, time running on: the second pass revisits the first one's views) and lets 1 s do.
    config = root / "loops.yaml"
    config.write_text("base: default\nname: loops\nbackend: {enabled: true, loop_min_age_s: 1.0, "
                      "keyframe_angle_deg: 10.0, verify_min_inliers: 20, verify_min_inlier_ratio: 0.2}\n")
    out = {name: root / name for name in ("off", "on", "on_again", "loops", "off_loops", "staged")}
    summaries = {
        "off": run(out["off"], "--sequential", "--backend", "off"),
        "on": run(out["on"], "--sequential", "--backend", "on"),
        "on_again": run(out["on_again"], "--sequential", "--backend", "on"),
        "loops": run(out["loops"], "--sequential", "--config", str(config), "--loops", "2"),
        "off_loops": run(out["off_loops"], "--sequential", "--config", str(config), "--loops", "2", "--backend", "off"),
        "staged": run(out["staged"], "--backend", "on"),
    }
    return out, summaries


def test_off_writes_no_graph_and_the_vo_twice(runs):
    out, summaries = runs
    assert summaries["off"]["backend"] is False
    for name in ("pose_graph.g2o", "loops.csv", "keyframes.txt", "pose_graph_landmarks.txt"):
        assert not os.path.exists(os.path.join(out["off"], name))
    assert open(out["off"] / "trajectory.txt").read() == open(out["off"] / "trajectory_vo.txt").read()


def pose_lines(path):
    return [line for line in open(path) if not line.startswith("#")]


def test_the_backend_never_changes_the_vo(runs):
    out, _ = runs
    reference = pose_lines(out["off"] / "trajectory.txt")
    assert len(reference) == FRAMES
    for name in ("on", "staged"):
        assert pose_lines(out[name] / "trajectory_vo.txt") == reference, name
    assert pose_lines(out["loops"] / "trajectory_vo.txt") == pose_lines(out["off_loops"] / "trajectory.txt")


def test_outputs_exist_and_describe_one_graph(runs):
    out, summaries = runs
    for name in ("on", "loops", "staged"):
        s, d = summaries[name], out[name]
        assert s["backend"] is True
        keyframes = [line.split() for line in open(d / "keyframes.txt") if not line.startswith("#")]
        assert len(keyframes) == s["backend_keyframes"] > 1
        assert all(len(k) == 16 for k in keyframes)
        ids = [int(k[0]) for k in keyframes]
        assert ids == sorted(ids) and len(set(ids)) == len(ids)
        references = [line for line in open(d / "pose_graph_landmarks.txt") if not line.startswith("#")]
        assert [int(r.split()[0]) for r in references] == ids
        g2o = open(d / "pose_graph.g2o").read().splitlines()
        vertices = [line for line in g2o if line.startswith("VERTEX_SE3:QUAT")]
        edges = [line for line in g2o if line.startswith("EDGE_SE3:QUAT")]
        assert len(vertices) == len(keyframes)
        assert len(edges) == len(keyframes) - 1 + s["backend_loops_accepted"]
        rows = loops(d)
        assert len(rows) == s["backend_loops_found"]
        assert sum(r["outcome"] == "accepted" for r in rows) == s["backend_loops_accepted"]
        assert s["backend_loops_found"] == s["backend_loops_accepted"] + s["backend_loops_rejected"]
        for r in rows:
            assert int(r["query_id"]) > int(r["candidate_id"])
            assert r["by_appearance"] == "1" or r["by_pose"] == "1"
            assert r["outcome"] == "accepted" or r["reason"]
        # Every keyframe's raw pose is the VO's pose at its stamp, its corrected pose the corrected trajectory's.
        vo_stamps, vo = poses(d / "trajectory_vo.txt")
        stamps, corrected = poses(d / "trajectory.txt")
        assert np.array_equal(stamps, vo_stamps)
        index = {round(t, 6): i for i, t in enumerate(stamps)}
        rows_at = [index[round(float(k[1]), 6)] for k in keyframes]
        raw_kf = np.array([[float(v) for v in k[2:9]] for k in keyframes])
        corrected_kf = np.array([[float(v) for v in k[9:16]] for k in keyframes])
        same_poses(raw_kf, vo[rows_at], 2e-6, 1e-6)
        same_poses(corrected_kf, corrected[rows_at], 2e-6, 1e-6)
        # The map follows the corrected keyframes.
        assert s["map_rebuilt_from_keyframes"] is True
        assert os.path.getsize(d / "map.bt") > 0


def test_without_an_accepted_loop_the_corrected_trajectory_is_the_raw_one(runs):
    out, summaries = runs
    assert summaries["on"]["backend_loops_accepted"] == 0  # the sample is shorter than loop_min_age_s
    _, vo = poses(out["on"] / "trajectory_vo.txt")
    _, corrected = poses(out["on"] / "trajectory.txt")
    same_poses(corrected, vo, 2e-6, 1e-6)


def test_accepted_loops_move_the_trajectory_only_a_little(runs):
    out, summaries = runs
    s = summaries["loops"]
    if s["backend_loops_accepted"] == 0:
        pytest.fail("no loop accepted on the sample played twice (loops.csv says why)")
    assert s["backend_optimisations"] > 0
    _, vo = poses(out["loops"] / "trajectory_vo.txt")
    _, corrected = poses(out["loops"] / "trajectory.txt")
    shift = np.linalg.norm(corrected[:, :3] - vo[:, :3], axis=1)
    # The VO alone is good to a few cm over these 4 s: a correction of decimetres would be a wrong loop.
    assert shift.max() > 0.0
    assert shift.max() < 0.10


def test_sequential_runs_are_deterministic(runs):
    out, _ = runs
    for name in ("trajectory.txt", "trajectory_vo.txt", "keyframes.txt", "loops.csv", "pose_graph.g2o",
                 "pose_graph_landmarks.txt"):
        first = open(out["on"] / name).read()
        if name == "loops.csv":  # verification times differ from run to run
            first = [r[:-1] for r in csv.reader(first.splitlines())]
            again = [r[:-1] for r in csv.reader(open(out["on_again"] / name).read().splitlines())]
            assert first == again
        else:
            assert first == open(out["on_again"] / name).read(), name
