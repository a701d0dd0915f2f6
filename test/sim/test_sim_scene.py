"""Unit tests of the simulated TurtleBot's renderer and trajectories (test/sim/sim_scene.py): geometry against
hand-computed values, the Kinect depth model's noise law and invalid pixels, the scripted motions."""
import math
import os
import sys

import numpy as np
import pytest

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sim_scene as sim  # noqa: E402

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))


def plain_scene():
    """An empty 10 x 10 x 3 m room, lit evenly, with one box."""
    room = sim.Box((-5.0, -5.0, 0.0), (5.0, 5.0, 3.0))
    box = sim.Box((2.0, -0.5, 0.0), (3.0, 0.5, 1.0))
    return sim.Scene("test", room, [box], [], ambient=1.0)


@pytest.fixture(scope="module")
def renderer():
    return sim.Renderer(plain_scene(), REPO_ROOT)


def test_mount_matches_the_urdf():
    cam = sim.base_to_camera(1.0, 2.0, 0.5 * math.pi)
    # The camera looks along the base's x axis (here world +y), is 0.2972 m high, 0.087 m behind the base centre.
    np.testing.assert_allclose(cam[:3, 2], [0.0, 1.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(cam[:3, 1], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(cam[:3, 3], [1.0 + 0.0125, 2.0 - 0.087, 0.2972], atol=1e-12)


def test_depth_of_a_box_face_and_the_far_wall(renderer):
    cam = sim.base_to_camera(0.0, 0.0, 0.0)
    view = renderer.render(cam, 0.0)
    cx, cy = int(round(sim.CX)), int(round(sim.CY))
    # The optical axis hits the box's near face at x = 2 (depth = 2 - camera x), horizontally.
    assert view.depth[cy, cx] == pytest.approx(2.0 - cam[0, 3], abs=1e-4)
    # A pixel far above the box sees the +x wall at x = 5 along its ray (depth is the z of the ray, = x distance).
    assert view.depth[5, cx] == pytest.approx(5.0 - cam[0, 3], abs=1e-4)
    # Above the box's top edge (z = 1 m at x = 2) the ray passes it: the row of the edge from the intrinsics.
    edge_row = sim.CY - sim.FY * (1.0 - cam[2, 3]) / (2.0 - cam[0, 3])
    assert view.depth[int(edge_row) - 2, cx] > 4.0
    assert view.depth[int(edge_row) + 2, cx] == pytest.approx(2.0 - cam[0, 3], abs=1e-3)
    assert np.all(np.isfinite(view.linear_rgb)) and view.linear_rgb.min() >= 0.0


def test_kinect_depth_noise_grows_with_distance_squared():
    kinect = sim.KinectModel(plain_scene(), seed=3)
    stds = {}
    for z in (1.0, 4.0):
        flat = np.full((sim.HEIGHT, sim.WIDTH), z)
        samples = np.stack([kinect.depth_mm(flat) for _ in range(3)]).astype(float)
        valid = samples[samples > 0]
        assert abs(np.mean(valid) - z * 1000.0) < 0.02 * z * z * 1000.0  # unbiased within a fraction of a step
        stds[z] = np.std(valid)
    # 16 x the distance squared: within the quantisation's granularity.
    assert 10.0 < stds[4.0] / stds[1.0] < 25.0
    assert 15.0 < stds[4.0] < 40.0  # [mm]; about 40 mm at 5 m (METHOD.md)


def test_kinect_invalid_pixels():
    kinect = sim.KinectModel(plain_scene(), seed=4)
    depth = np.full((sim.HEIGHT, sim.WIDTH), 2.0)
    depth[:, 400:] = 7.0                      # beyond range
    depth[100:200, 100:200] = 1.0              # a near object: its outline is a depth edge
    depth[300:310, 300:310] = 0.3              # nearer than the sensor measures
    out = kinect.depth_mm(depth)
    assert np.all(out[:, 400:] == 0)
    assert np.all(out[300:310, 300:310] == 0)
    assert np.all(out[:, :sim.REGISTRATION_BORDER_PX] == 0)
    assert np.all(out[99:101, 120:180] == 0) and np.all(out[150, 98:102] == 0)   # the edges
    assert np.mean(out[120:180, 120:180] > 0) > 0.99                              # the inside stays
    assert out.dtype == np.uint16


def test_exposure_saturates_and_noise_is_bounded():
    kinect = sim.KinectModel(plain_scene(), seed=5)
    bright = kinect.rgb(np.full((sim.HEIGHT, sim.WIDTH, 3), 5.0, np.float32), 0.0)
    dark = kinect.rgb(np.full((sim.HEIGHT, sim.WIDTH, 3), 1e-4, np.float32), 0.0)
    assert np.mean(bright >= 250) > 0.9
    assert np.mean(dark) < 12.0 and bright.dtype == np.uint8


def test_trajectories_reach_their_targets_within_the_speed_limits():
    rotation = sim.TrajectoryBuilder((0.0, 0.0, 0.0)).still(1.0).turn(-4.0 * math.pi).still(0.5).build()
    assert rotation.poses[-1, 2] == pytest.approx(-4.0 * math.pi, abs=1e-9)
    rate = np.abs(np.diff(rotation.poses[:, 2])) * rotation.rate
    assert rate.max() <= 0.5 * math.pi * 1.001
    forth_back = sim.TrajectoryBuilder((1.0, 2.0, 0.3)).straight(0.3).straight(-0.3).build()
    np.testing.assert_allclose(forth_back.poses[-1], [1.0, 2.0, 0.3], atol=1e-9)
    speed = np.linalg.norm(np.diff(forth_back.poses[:, :2], axis=0), axis=1) * forth_back.rate
    assert speed.max() <= 0.4 * 1.001
    turned_at_top = forth_back.at(np.array([forth_back.times[len(forth_back.times) // 2]]))[0]
    assert math.hypot(turned_at_top[0] - 1.0, turned_at_top[1] - 2.0) == pytest.approx(0.3, abs=1e-3)


def test_every_scenario_keeps_clear_of_the_furniture():
    import render_scenario
    for name in render_scenario.SCENARIOS:
        for short in (False, True):
            render_scenario.scenario_trajectory(name, short)  # raises on a collision
    into_the_table = sim.TrajectoryBuilder((4.0, 2.9, 0.0)).straight(1.5).build()
    with pytest.raises(ValueError):
        render_scenario.check_clearance(sim.living_room(), into_the_table)
