"""Tests of the back-end's revisit cases (render_scenario.py circuit / aliasing), the ground-truth loop labels
(loop_labels.py) and the evaluation's loop and end-point figures (evaluate_backend.py), without timing and
without running the VO: the two rooms render alike, the circuit closes, frames drop in bursts, the labels and
the false-loop count are right on hand-made trajectories."""
import csv
import math
import os
import sys

import numpy as np
import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import evaluate_backend  # noqa: E402
import loop_labels  # noqa: E402
import render_scenario  # noqa: E402
import sim_scene as sim  # noqa: E402

REPO_ROOT = os.path.abspath(os.path.join(HERE, "..", ".."))


@pytest.fixture(scope="module")
def twin_renderer():
    return sim.Renderer(sim.twin_rooms(), REPO_ROOT)


def test_room_b_is_room_a_moved_by_the_pitch():
    scene = sim.twin_rooms()
    boxes = scene.boxes
    copies = [b for b in boxes if b.look_of is not None and b.look_of > 0]
    assert len(copies) >= 6
    for b in copies:
        a = boxes[b.look_of - 1]
        np.testing.assert_allclose(np.array(b.lo) - np.array(a.lo), [sim.TWIN_PITCH, 0.0, 0.0], atol=1e-12)
        np.testing.assert_allclose(np.array(b.hi) - np.array(a.hi), [sim.TWIN_PITCH, 0.0, 0.0], atol=1e-12)
        # The texture repeats a whole number of times over the pitch, so the copy's texture lines up.
        periods = sim.TWIN_PITCH / (2 * sim.TEXTURE_SIZE * a.texel)
        assert periods == pytest.approx(round(periods), abs=1e-9)
    lamps_a = [l for l in scene.lamps if l.x_range[0] == 0.0]
    lamps_b = [l for l in scene.lamps if l.x_range[0] == sim.TWIN_PITCH]
    assert len(lamps_a) == len(lamps_b) > 0
    for la, lb in zip(lamps_a, lamps_b):
        assert lb.position[0] - la.position[0] == pytest.approx(sim.TWIN_PITCH)
        assert lb.power == la.power


@pytest.mark.parametrize("x, y, theta", [(1.2, 2.5, 0.5 * math.pi), (2.0, 1.5, -2.5), (3.0, 3.0, -0.5 * math.pi)])
def test_the_same_place_in_both_rooms_looks_the_same(twin_renderer, x, y, theta):
    a = twin_renderer.render(sim.base_to_camera(x, y, theta), 0.0)
    b = twin_renderer.render(sim.base_to_camera(x + sim.TWIN_PITCH, y, theta), 0.0)
    np.testing.assert_allclose(b.depth, a.depth, atol=1e-4)
    np.testing.assert_allclose(b.linear_rgb, a.linear_rgb, atol=1e-4)
    assert a.linear_rgb.std() > 0.02   # textured, not a blank image that trivially matches


def test_only_views_of_the_door_differ(twin_renderer):
    # Looking east in A the door to B is in view; at the same place in B the east wall is solid.
    a = twin_renderer.render(sim.base_to_camera(3.0, 2.5, 0.0), 0.0)
    b = twin_renderer.render(sim.base_to_camera(3.0 + sim.TWIN_PITCH, 2.5, 0.0), 0.0)
    differs = np.abs(a.depth - b.depth) > 1e-3
    assert 0.02 < differs.mean() < 0.5
    assert np.all(a.depth[differs] > b.depth[differs] - 1e-3)   # through the door A sees further


def test_the_circuit_closes_three_laps_of_ten_to_fifteen_metres():
    scene, traj, info = render_scenario.scenario_trajectory("circuit", short=False)
    assert info["laps"] == 3
    assert 10.0 <= info["lap_length_m"] <= 15.0
    start, end = traj.poses[0], traj.poses[-1]
    np.testing.assert_allclose(end[:2], start[:2], atol=1e-6)
    assert end[2] - start[2] == pytest.approx(3 * 2.0 * math.pi, abs=1e-6)
    path = np.sum(np.hypot(np.diff(traj.poses[:, 0]), np.diff(traj.poses[:, 1])))
    assert path == pytest.approx(3 * info["lap_length_m"], rel=1e-6)
    # It passes through the dim half of the room (far from both lamps) and along the plain walls.
    lamps = np.array([l.position[:2] for l in scene.lamps])
    nearest_lamp = np.min(np.linalg.norm(traj.poses[:, None, :2] - lamps[None], axis=2), axis=1)
    assert nearest_lamp.max() > 3.0
    assert scene.shutter_s > 0.0 and min(scene.room.face_contrast) < 0.5


def test_the_short_circuit_closes_too():
    _, traj, info = render_scenario.scenario_trajectory("circuit", short=True)
    np.testing.assert_allclose(traj.poses[-1][:2], traj.poses[0][:2], atol=1e-6)
    assert traj.times[-1] < 40.0


def test_the_aliasing_route_visits_both_rooms_and_returns():
    _, traj, _ = render_scenario.scenario_trajectory("aliasing", short=False)
    width = sim.TWIN_ROOM[0]
    x = traj.poses[:, 0]
    in_a, in_b = x < width, x > sim.TWIN_PITCH
    assert in_a.any() and in_b.any()
    np.testing.assert_allclose(traj.poses[-1][:2], traj.poses[0][:2], atol=1e-6)
    # The loop in B is the loop in A moved by the pitch: for every pose in B, one in A at the same place.
    # (but the way from the door to the loop's start, whose twin in A lies west of the start, never driven).
    b_points = traj.poses[in_b][::50, :2] - [sim.TWIN_PITCH, 0.0]
    b_points = b_points[b_points[:, 0] > traj.poses[0, 0] - 1e-6]
    a_points = traj.poses[in_a][:, :2]
    gaps = np.min(np.linalg.norm(b_points[:, None] - a_points[None], axis=2), axis=1)
    assert gaps.max() < 0.01
    # Where it crosses the wall it goes through the door.
    crossing = (x > width) & (x < sim.TWIN_PITCH)
    door_lo, door_hi, _ = sim.TWIN_DOOR
    y = traj.poses[crossing, 1]
    assert np.all((y > door_lo + render_scenario.BASE_RADIUS) & (y < door_hi - render_scenario.BASE_RADIUS))


def test_frames_drop_in_bursts_while_moving_and_reproducibly():
    _, traj, info = render_scenario.scenario_trajectory("circuit", short=False)
    frames = int(math.floor(traj.times[-1] * sim.FPS)) + 1
    poses = traj.at(np.arange(frames) / sim.FPS)
    dropped = render_scenario.dropped_frames(poses, seed=1)
    assert dropped == render_scenario.dropped_frames(poses, seed=1)
    assert dropped != render_scenario.dropped_frames(poses, seed=2)
    assert 0.01 <= len(dropped) / frames <= 0.02
    assert min(dropped) >= info["lead_in_s"] * sim.FPS
    runs = np.split(np.array(dropped), np.flatnonzero(np.diff(dropped) > 1) + 1)
    assert len(runs) >= 3 and np.mean([len(r) for r in runs]) >= 2.0


def test_the_gyro_odometry_drifts_by_the_bias(tmp_path):
    _, traj, _ = render_scenario.scenario_trajectory("circuit", short=True)
    frame_times = np.arange(int(traj.times[-1] * sim.FPS)) / sim.FPS
    render_scenario.write_gyro_odometry(str(tmp_path), traj, frame_times, seed=1)
    rows = np.loadtxt(tmp_path / "odometry.txt")
    assert rows.shape == (len(frame_times), 4)
    true_turn = traj.at(frame_times[-1:])[0, 2] - traj.poses[0, 2]
    drift = rows[-1, 3] - true_turn
    # The bias's drift and the integrated noise's random walk (4 sigma).
    walk = render_scenario.GYRO_NOISE / render_scenario.ODOMETRY_RATE * math.sqrt(
        frame_times[-1] * render_scenario.ODOMETRY_RATE)
    assert drift == pytest.approx(render_scenario.GYRO_BIAS * frame_times[-1], abs=4.0 * walk)
    assert drift > 0.0
    # It comes back near, not onto, its start: the lap's odometry error.
    assert 0.0 < np.hypot(rows[-1, 1], rows[-1, 2]) < 0.1


def test_motion_blur_smears_along_the_turn_and_keeps_the_light():
    rng = np.random.default_rng(0)
    image = rng.random((sim.HEIGHT, sim.WIDTH, 3)).astype(np.float32)
    blurred = sim.motion_blur(image, 10.0 / sim.FX)       # a 10 px shift during the exposure
    assert blurred.mean() == pytest.approx(image.mean(), rel=1e-3)
    # Horizontal neighbours become alike, vertical ones stay independent.
    horizontal = np.abs(np.diff(blurred, axis=1)).mean()
    vertical = np.abs(np.diff(blurred, axis=0)).mean()
    assert horizontal < 0.3 * vertical
    assert sim.motion_blur(image, 0.5 / sim.FX) is image  # under a pixel: untouched


def circle_trajectory(laps: float, radius: float = 1.0, period_s: float = 20.0, rate: float = 10.0):
    """A camera driving a circle (looking along its direction of travel), laps times."""
    t = np.arange(0.0, laps * period_s, 1.0 / rate)
    phi = 2.0 * math.pi * t / period_s
    poses = np.tile(np.eye(4), (len(t), 1, 1))
    for k, a in enumerate(phi):
        poses[k] = sim.base_to_camera(radius * math.cos(a), radius * math.sin(a), a + 0.5 * math.pi)
    return t, poses


def test_labels_pair_the_second_lap_with_the_first_only():
    t, poses = circle_trajectory(laps=2.0)
    pairs = loop_labels.revisit_pairs(t, poses)
    assert len(pairs) > 0
    for i, j in pairs:
        assert t[j] - t[i] > loop_labels.MIN_GAP_S
        # The same phase of the circle (within what 0.5 m and 30 deg allow): the end of the first lap
        # revisits its start too.
        phase = (t[j] - t[i]) % 20.0
        assert min(phase, 20.0 - phase) < 20.0 * 30.0 / 360.0 + 1e-9
    # Every pose of the second lap revisits the first.
    revisiting = set(pairs[:, 1].tolist())
    assert len(revisiting) >= 0.9 * np.sum(t >= 20.0)


def test_labels_need_the_camera_to_leave_and_to_look_the_same_way():
    still = np.tile(sim.base_to_camera(1.0, 1.0, 0.0), (200, 1, 1))
    t = np.arange(200) / 10.0
    assert len(loop_labels.revisit_pairs(t, still)) == 0   # 20 s standing still revisits nothing
    # Out and back along a line: the way back looks the other way (180 deg), so no pair; a turn at the start
    # to look the first way again makes one.
    out = [sim.base_to_camera(x, 0.0, 0.0) for x in np.linspace(0.0, 3.0, 60)]
    back = [sim.base_to_camera(x, 0.0, math.pi) for x in np.linspace(3.0, 0.0, 60)]
    poses = np.stack(out + back)
    assert len(loop_labels.revisit_pairs(np.arange(120) / 10.0, poses)) == 0
    poses = np.stack(out + back + [sim.base_to_camera(0.0, 0.0, 0.0)] * 5)
    pairs = loop_labels.revisit_pairs(np.arange(125) / 10.0, poses)
    assert len(pairs) > 0 and set(pairs[:, 1].tolist()) <= set(range(120, 125))
    # 0.6 m apart, the same way: not the same place; 0.4 m: the same.
    a = sim.base_to_camera(0.0, 0.0, 0.0)
    assert not loop_labels.same_place(a, sim.base_to_camera(0.0, 0.6, 0.0))
    assert loop_labels.same_place(a, sim.base_to_camera(0.0, 0.4, 0.0))
    assert not loop_labels.same_place(a, sim.base_to_camera(0.0, 0.0, math.radians(35.0)))


def write_tum(path, stamps, poses):
    quats = evaluate_backend._quaternions(poses)
    with open(path, "w") as f:
        for s, p, q in zip(stamps, poses, quats):
            f.write(f"{s:.6f} {p[0, 3]:.6f} {p[1, 3]:.6f} {p[2, 3]:.6f} {q[0]:.7f} {q[1]:.7f} {q[2]:.7f} {q[3]:.7f}\n")


def test_loop_figures_count_an_aliased_loop_as_false(tmp_path):
    t, poses = circle_trajectory(laps=2.0)
    # A twin of the circle 5.12 m away: the ground truth has the second lap there (the robot drove into room B).
    twin = poses.copy()
    twin[t >= 20.0, 0, 3] += sim.TWIN_PITCH
    write_tum(tmp_path / "groundtruth.txt", t, twin)
    gt = loop_labels.GroundTruth.load(str(tmp_path / "groundtruth.txt"))
    keyframes = np.arange(0, len(t), 10)
    with open(tmp_path / "keyframes.txt", "w") as f:
        for k, i in enumerate(keyframes):
            f.write(f"{k} {t[i]:.6f} 0 0 0 0 0 0 1\n")
    # Accepted: keyframe 20 s -> 0 s (aliased: 5 m apart); 25 s -> 24 s (same place but too recent to be a
    # revisit, still a true loop); 19 s -> 0 s (the end of the first lap revisits its start); rejected: one.
    with open(tmp_path / "loops.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["query_id", "candidate_id", "query_stamp", "candidate_stamp", "by_appearance", "by_pose", "score",
                    "outcome", "reason", "inliers", "verify_ms"])
        w.writerow([20, 0, "20.0", "0.0", 1, 0, 0.3, "accepted", "", 80, 2.0])
        w.writerow([25, 24, "25.0", "24.0", 0, 1, 0.1, "accepted", "", 120, 1.0])
        w.writerow([25, 3, "25.0", "3.0", 1, 0, 0.05, "rejected", "too few inliers", 9, 0.5])
        w.writerow([19, 0, "19.0", "0.0", 1, 0, 0.2, "Accepted", "", 60, 1.5])
    figures = evaluate_backend.loop_figures(gt, str(tmp_path), loop_labels.MIN_GAP_S)
    assert figures["candidates"] == 4 and figures["accepted"] == 3 and figures["false"] == 1
    assert figures["precision"] == pytest.approx(2.0 / 3.0)
    assert figures["false_loops"][0]["distance_m"] == pytest.approx(sim.TWIN_PITCH, abs=0.01)
    assert figures["rejected_reasons"] == {"too few inliers": 1}
    assert figures["verify_ms_per_query_max"] == pytest.approx(2.0)  # query 25: 1.0 + 0.5 ms
    # Only the ends of the laps revisit (the twin circle's second lap is in the other room): the keyframe at
    # 19 s its lap's start (found), the one at 39 s the start of its own lap at 20 s (missed).
    assert figures["revisiting_keyframes"] == 2
    assert figures["recall"] == pytest.approx(0.5)


def test_end_point_error_is_how_far_from_the_truth_the_run_ends(tmp_path):
    t, poses = circle_trajectory(laps=1.0)
    write_tum(tmp_path / "gt.txt", t, poses)
    gt = loop_labels.GroundTruth.load(str(tmp_path / "gt.txt"))
    # The same motion seen from elsewhere (a fixed transform: no error), then with the last pose 0.15 m off.
    offset = np.eye(4)
    offset[:3, 3] = [5.0, -2.0, 0.3]
    moved = offset @ poses
    write_tum(tmp_path / "est.txt", t, moved)
    est = loop_labels.tm.load_tum_trajectory(str(tmp_path / "est.txt"))
    assert evaluate_backend.end_point_error(gt, est)["end_error_m"] == pytest.approx(0.0, abs=1e-5)
    moved[-1, 0, 3] += 0.15
    write_tum(tmp_path / "est.txt", t, moved)
    est = loop_labels.tm.load_tum_trajectory(str(tmp_path / "est.txt"))
    assert evaluate_backend.end_point_error(gt, est)["end_error_m"] == pytest.approx(0.15, abs=1e-4)


def test_looped_ground_truth_follows_the_runners_stamps(tmp_path):
    t, poses = circle_trajectory(laps=1.0)
    write_tum(tmp_path / "gt.txt", t, poses)
    span = 20.0
    gt = loop_labels.GroundTruth.load(str(tmp_path / "gt.txt"), loops=2, loop_span_s=span)
    second, ok = gt.at(t[:5] + span)
    assert ok.all()
    np.testing.assert_allclose(second, poses[:5], atol=1e-6)


def test_revisit_frames_do_not_depend_on_how_the_render_is_split(tmp_path):
    # Frame 1 rendered after frame 0 in one process, and alone in another (render_scenario --jobs).
    for sub in ("whole", "alone"):
        os.makedirs(tmp_path / sub / "rgb")
        os.makedirs(tmp_path / sub / "depth")
    whole = render_scenario.render_range("aliasing", True, 5, str(tmp_path / "whole"), 0, 2, log=lambda m: None)
    alone = render_scenario.render_range("aliasing", True, 5, str(tmp_path / "alone"), 1, 2, log=lambda m: None)
    np.testing.assert_array_equal(whole[1], alone[0])
    stamp = f"{1 / sim.FPS:.6f}"
    for name in (f"rgb/{stamp}.jpg", f"depth/{stamp}.png"):
        assert (tmp_path / "whole" / name).read_bytes() == (tmp_path / "alone" / name).read_bytes()
    assert not np.array_equal(whole[0], whole[1])   # still frames: the same view, new noise
