#!/usr/bin/env python3
"""Renders a simulated TurtleBot scenario into a TUM-format directory the stand-in Kinect serves.

    render_scenario.py SCENARIO --out DIR [--short] [--seed N]

Scenarios (METHOD.md's control datasets and two more): static (2 min still), rotation (5 turns clockwise in place at
0.5*pi rad/s), translation (10 x forward and back by 30 cm at 0.4 m/s), square (a 3 m square, left turns),
corridor (8 m down a corridor whose far lights go off on the way). --short renders the few-second versions the
rostests use (static 4 s, 1 turn, 2 x forward/back). Every scenario starts with LEAD_IN seconds still, so the
graph is up before the robot moves (the stand-in's frames run from when the driver opens the device).

Writes into DIR: rgb/*.jpg, depth/*.png (16-bit, mm), rgb.txt, depth.txt, associations.txt, dataset.yaml (as
bags/tum_fr1_rpy_sample/ has them), groundtruth.txt (camera optical frame in the world, TUM format, frame times
from 0), base_groundtruth.txt (the base's true pose, TUM format, 100 Hz), base_script.txt (t x y theta of the base
relative to its start, 100 Hz: what kobuki_sim follows), frame_signatures.npy (depth values of fixed pixels per
frame: lets a listener tell which frame it receives), frame_signatures_rgb.npy (the same for the decoded colour
images' green channel: tells whether a colour/depth pair is of one frame), scenario.json. An existing DIR with the
same scenario.json is reused (a cache).
"""
import argparse
import hashlib
import json
import math
import multiprocessing
import os
import sys
import time

import cv2
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import sim_scene as sim  # noqa: E402

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
sys.path.insert(0, os.path.join(REPO_ROOT, "kinect_vo", "src"))
from kinect_vo_tools import tum  # noqa: E402  (needs the path above)
LEAD_IN = 6.0          # [s] still at the start: roslaunch, the nodelets and the subscriptions come up meanwhile
#: [s] still at the start of the revisit scenarios, which are long and made for kinect_vo_offline (no graph to
#: wait for): rendering time goes into the motion.
REVISIT_LEAD_IN = 1.0
LEAD_OUT = 1.5         # [s] still at the end: the last motion is seen settled
SCRIPT_RATE = 100.0    # [Hz] of base_script.txt / base_groundtruth.txt
SIGNATURE_PIXELS = 256
SCENARIOS = ("static", "rotation", "translation", "square", "corridor", "circuit", "aliasing")
#: Revisit scenarios (the back-end's cases): their associations.txt misses a few frames in bursts, as a loaded
#: driver drops them, and they carry the drifting gyro odometry of the base (odometry.txt).
REVISIT_SCENARIOS = ("circuit", "aliasing")
DROP_FRACTION = 0.015        # [-] of the moving frames missing from associations.txt
DROP_BURST = (2, 8)          # [frames] length of one burst of missing frames, inclusive
#: Bump when the renderer or a scenario changes: cached directories are then rendered again.
RENDER_VERSION = 4


def scenario_trajectory(name: str, short: bool) -> (sim.Scene, sim.Trajectory, dict):
    """The scene, the base trajectory (from t = 0, lead-in included) and the scenario's nominal figures."""
    if name == "corridor":
        scene = sim.corridor()
        start = (1.0, 1.1, 0.0)
    elif name == "circuit":
        scene = sim.dim_living_room()
        start = CIRCUIT_SHORT[0] if short else CIRCUIT[0]
    elif name == "aliasing":
        scene = sim.twin_rooms()
        start = (1.2, 2.5, 0.0)
    else:
        scene = sim.living_room()
        # Clear of the furniture with the base's radius (0.18 m) on every path.
        start = (1.9, 1.6, 0.0) if name == "square" else (3.2, 2.8, 0.3)
    lead_in = REVISIT_LEAD_IN if name in REVISIT_SCENARIOS else LEAD_IN
    b = sim.TrajectoryBuilder(start).still(lead_in)
    info = {}
    if name == "static":
        seconds = 4.0 if short else 120.0
        b.still(seconds)
        info = {"still_s": seconds}
    elif name == "rotation":
        turns = 1 if short else 5
        b.turn(-2.0 * math.pi * turns)  # clockwise = negative yaw about z up
        info = {"turns": turns, "rate_rad_s": 0.5 * math.pi}
    elif name == "translation":
        reps = 2 if short else 10
        for _ in range(reps):
            b.straight(0.3).still(0.2).straight(-0.3).still(0.2)
        info = {"repetitions": reps, "distance_m": 0.3, "speed_m_s": 0.4}
    elif name == "square":
        side = 1.0 if short else 3.0
        for _ in range(4):
            b.straight(side).still(0.3).turn(0.5 * math.pi).still(0.3)
        info = {"side_m": side}
    elif name == "corridor":
        length = 3.0 if short else 8.0
        b.straight(length)
        info = {"length_m": length, "lights_off_at_s": 12.0}
    elif name == "circuit":
        # Counter-clockwise laps of a rectangle through the lit south-east and the dark north-west of the room,
        # quicker than the control scenarios (0.5 m/s, turns at 0.6 pi rad/s, blurred by the exposure).
        (x0, y0, _), (width, height), laps = CIRCUIT_SHORT if short else CIRCUIT
        for _ in range(laps):
            for side in (width, height, width, height):
                b.straight(side, speed=CIRCUIT_SPEED).turn(0.5 * math.pi, rate=CIRCUIT_TURN_RATE, accel=4.0)
        info = {"laps": laps, "rectangle_m": [width, height], "lap_length_m": 2.0 * (width + height),
                "speed_m_s": CIRCUIT_SPEED, "turn_rate_rad_s": CIRCUIT_TURN_RATE}
    elif name == "aliasing":
        # Room A: a loop back to the start; through the door into room B; the same loop at the same place in B
        # (every view there but the door's was seen in A); back through the door to the start in A.
        def room_loop():
            b.turn(-0.5 * math.pi)
            for side in (1.3, 2.3, 2.6, 2.3, 1.3):
                b.straight(side, speed=0.5).turn(0.5 * math.pi)
        if short:
            b.turn(2.0 * math.pi).straight(sim.TWIN_PITCH, speed=0.5).turn(2.0 * math.pi)
        else:
            room_loop()
            b.straight(sim.TWIN_PITCH, speed=0.5)
            room_loop()
            b.turn(math.pi).straight(sim.TWIN_PITCH, speed=0.5).turn(math.pi)
        info = {"room_pitch_m": sim.TWIN_PITCH, "rooms": "A then B then A" if not short else "A then B"}
    else:
        raise ValueError(f"unknown scenario '{name}' (one of {', '.join(SCENARIOS)})")
    b.still(LEAD_OUT)
    traj = b.build()
    check_clearance(scene, traj)
    info.update({"scenario": name, "short": short, "lead_in_s": lead_in, "duration_s": float(traj.times[-1]),
                 "start_pose": list(start)})
    return scene, traj, info


#: The circuit: start pose (x, y, theta), rectangle (x side, y side) [m], laps. 2 x (3.4 + 3.0) = 12.8 m a lap.
CIRCUIT = ((1.5, 1.2, 0.0), (3.4, 3.0), 3)
CIRCUIT_SHORT = ((2.5, 2.0, 0.0), (1.6, 1.2), 1)
CIRCUIT_SPEED = 0.5                   # [m/s]
CIRCUIT_TURN_RATE = 0.6 * math.pi     # [rad/s]

BASE_RADIUS = 0.18    # [m] the Kobuki's footprint, with a little margin
BASE_HEIGHT = 0.45    # [m] the TurtleBot with its Kinect


def check_clearance(scene, traj) -> None:
    """Raises when the base would drive through furniture (the camera would see the inside of a box)."""
    xy = traj.poses[::10, :2]
    for box in scene.boxes:
        if box.lo[2] > BASE_HEIGHT:
            continue
        dx = np.maximum(np.maximum(box.lo[0] - xy[:, 0], xy[:, 0] - box.hi[0]), 0.0)
        dy = np.maximum(np.maximum(box.lo[1] - xy[:, 1], xy[:, 1] - box.hi[1]), 0.0)
        if np.any(np.hypot(dx, dy) < BASE_RADIUS):
            raise ValueError(f"the {scene.name} trajectory drives into the box {box.lo}-{box.hi}")
    room = scene.room
    if np.any(xy < np.array(room.lo[:2]) + BASE_RADIUS) or np.any(xy > np.array(room.hi[:2]) - BASE_RADIUS):
        raise ValueError(f"the {scene.name} trajectory leaves the room")


def dropped_frames(poses: np.ndarray, seed: int) -> list:
    """Indices of the frames a loaded driver drops: DROP_FRACTION of the moving frames, in bursts of DROP_BURST
    frames at random places while the robot moves (drops in the still lead-in would cost the VO nothing)."""
    rng = np.random.default_rng(seed + 1000)
    moving = np.flatnonzero(np.any(np.abs(np.diff(poses, axis=0)) > 1e-9, axis=1)) + 1
    if moving.size == 0:
        return []
    wanted = int(round(DROP_FRACTION * moving.size))
    dropped = set()
    while len(dropped) < wanted:
        start = int(rng.choice(moving))
        length = int(rng.integers(DROP_BURST[0], DROP_BURST[1] + 1))
        dropped.update(range(start, min(start + length, len(poses) - 1)))
    return sorted(dropped)


#: The base odometry's error model, kobuki_sim's defaults (kobuki_bridge/include/kobuki_bridge/sim/simulated_base.h):
#: the heading integrates a biased, noisy gyro; distances are the encoders' with wheel slip.
GYRO_BIAS = 4.0e-4      # [rad/s]
GYRO_NOISE = 0.002      # [rad/s] per 100 Hz sample
WHEEL_SLIP = 0.003      # [-] the ground moves this much less than the wheels turn
ODOMETRY_RATE = 100.0   # [Hz] of the integration


def write_gyro_odometry(out: str, traj, frame_times: np.ndarray, seed: int) -> None:
    """odometry.txt (t x y theta, the format dataset.launch's player publishes as base odometry): what the
    Kobuki's odometry would report, from the start pose at 0, integrated at 100 Hz with a drifting gyro."""
    rng = np.random.default_rng(seed + 2000)
    t = np.arange(0.0, traj.times[-1] + 1e-9, 1.0 / ODOMETRY_RATE)
    truth = traj.at(t)
    d_theta = np.diff(truth[:, 2])
    heading_true = truth[:-1, 2] + 0.5 * d_theta
    ds = (np.cos(heading_true) * np.diff(truth[:, 0]) + np.sin(heading_true) * np.diff(truth[:, 1]))
    rate = d_theta * ODOMETRY_RATE + GYRO_BIAS + GYRO_NOISE * rng.standard_normal(d_theta.size)
    theta = np.concatenate([[0.0], np.cumsum(rate / ODOMETRY_RATE)])
    mid = theta[:-1] + 0.5 * np.diff(theta)
    step = ds * (1.0 - WHEEL_SLIP)
    x = np.concatenate([[0.0], np.cumsum(step * np.cos(mid))])
    y = np.concatenate([[0.0], np.cumsum(step * np.sin(mid))])
    with open(os.path.join(out, "odometry.txt"), "w") as f:
        f.write("# base odometry per frame: t x y theta [s m m rad] (simulated Kobuki: drifting gyro, wheel slip)\n")
        for ft in frame_times:
            f.write(f"{ft:.6f} {np.interp(ft, t, x):.6f} {np.interp(ft, t, y):.6f} {np.interp(ft, t, theta):.7f}\n")


def signature_pixels(seed: int = 7) -> np.ndarray:
    """Fixed pixel indices (flattened) away from the invalid border and the robot's plate."""
    rng = np.random.default_rng(seed)
    ys = rng.integers(20, 360, SIGNATURE_PIXELS)
    xs = rng.integers(20, sim.WIDTH - 20, SIGNATURE_PIXELS)
    return ys * sim.WIDTH + xs


def write_colour_signatures(out: str, pixels: np.ndarray) -> None:
    """frame_signatures_rgb.npy: the green values at `pixels` of every colour image as a decoder reads it back
    (the JPEG's, not the rendered ones), in associations.txt's order. The colour noise makes them unique per
    frame: still frames differ from each other in about a third of the pixels."""
    names = [a.rgb for a in tum.read_associations(out, strict=True)]
    signatures = np.zeros((len(names), len(pixels)), np.uint8)
    for i, name in enumerate(names):
        signatures[i] = cv2.imread(os.path.join(out, name), cv2.IMREAD_COLOR)[:, :, 1].reshape(-1)[pixels]
    np.save(os.path.join(out, "frame_signatures_rgb.npy"), signatures)


def render_range(name: str, short: bool, seed: int, out: str, first: int, end: int, log=print) -> np.ndarray:
    """Renders frames [first, end) of a scenario into out/rgb and out/depth; returns their depth signatures.
    The revisit scenarios seed the sensor noise per frame (any split of the frames renders the same); the control
    scenarios draw it from one generator in frame order, as they always did (their caches stay valid)."""
    scene, traj, _ = scenario_trajectory(name, short)
    renderer = sim.Renderer(scene, REPO_ROOT)
    kinect = sim.KinectModel(scene, seed)
    frame_times = np.arange(end) / sim.FPS
    poses = traj.at(frame_times)
    pixels = signature_pixels()
    signatures = np.zeros((end - first, SIGNATURE_PIXELS), np.uint16)
    started = time.time()
    last_view, last_pose = None, None
    lamp_state = None
    for i in range(first, end):
        t = frame_times[i]
        cam = sim.base_to_camera(*poses[i])
        if name in REVISIT_SCENARIOS:
            kinect.rng = np.random.default_rng((seed, i))
        lamps_now = tuple(bool(l.switch and l.switch[0] <= t < l.switch[1]) for l in scene.lamps)
        # A still robot under unchanged lights sees the same scene: only the sensor noise differs.
        if last_view is None or not np.allclose(poses[i], last_pose, atol=1e-9) or lamps_now != lamp_state:
            last_view = renderer.render(cam, t)
            last_pose, lamp_state = poses[i].copy(), lamps_now
        depth = kinect.depth_mm(last_view.depth)
        around = traj.at(np.array([t - 0.005, t + 0.005]))
        yaw_rate = float(around[1, 2] - around[0, 2]) / 0.01
        rgb = kinect.rgb(last_view.linear_rgb, t, yaw_rate)
        stamp = f"{t:.6f}"
        cv2.imwrite(os.path.join(out, "rgb", stamp + ".jpg"), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR),
                    [cv2.IMWRITE_JPEG_QUALITY, 95])
        cv2.imwrite(os.path.join(out, "depth", stamp + ".png"), depth, [cv2.IMWRITE_PNG_COMPRESSION, 1])
        signatures[i - first] = depth.reshape(-1)[pixels]
        done = i + 1 - first
        if done % 300 == 0:
            log(f"{name}: frames {first}-{end}: {done}/{end - first}, "
                f"{(time.time() - started) / done * 1e3:.0f} ms per frame")
    return signatures


def write_tum(out: str, name: str, short: bool, seed: int, log=print, jobs: int = 1) -> dict:
    scene, traj, info = scenario_trajectory(name, short)
    key = {"version": RENDER_VERSION, "scenario": name, "short": short, "seed": seed,
           "fx": sim.FX, "lead_in": info["lead_in_s"], "start": list(info["start_pose"]),
           "duration": round(float(traj.times[-1]), 3)}
    if name in REVISIT_SCENARIOS:
        key["noise"] = "per frame"
    stamp_file = os.path.join(out, "scenario.json")
    if os.path.exists(stamp_file):
        with open(stamp_file) as f:
            old = json.load(f)
        if old.get("key") == key and old.get("complete"):
            log(f"{out}: cached ({old['frames']} frames)")
            if not os.path.exists(os.path.join(out, "frame_signatures_rgb.npy")):
                write_colour_signatures(out, np.load(os.path.join(out, "signature_pixels.npy")))
            return old
    os.makedirs(os.path.join(out, "rgb"), exist_ok=True)
    os.makedirs(os.path.join(out, "depth"), exist_ok=True)
    frames = int(math.floor(traj.times[-1] * sim.FPS)) + 1
    frame_times = np.arange(frames) / sim.FPS
    poses = traj.at(frame_times)
    pixels = signature_pixels()
    started = time.time()
    if jobs > 1 and name in REVISIT_SCENARIOS:
        # Contiguous ranges in worker processes; the noise is seeded per frame, so the frames do not depend on
        # how they were split.
        bounds = np.linspace(0, frames, jobs + 1).astype(int)
        with multiprocessing.get_context("fork").Pool(jobs) as pool:
            parts = pool.starmap(render_range, [(name, short, seed, out, int(lo), int(hi), log)
                                                for lo, hi in zip(bounds[:-1], bounds[1:])])
        signatures = np.concatenate(parts)
    else:
        signatures = render_range(name, short, seed, out, 0, frames, log)
    assoc, rgb_list, depth_list, gt = [], [], [], []
    for i in range(frames):
        stamp = f"{frame_times[i]:.6f}"
        cam = sim.base_to_camera(*poses[i])
        assoc.append(f"{stamp} rgb/{stamp}.jpg {stamp} depth/{stamp}.png")
        rgb_list.append(f"{stamp} rgb/{stamp}.jpg")
        depth_list.append(f"{stamp} depth/{stamp}.png")
        q = sim.rotation_to_quaternion(cam[:3, :3])
        gt.append(f"{stamp} {cam[0, 3]:.6f} {cam[1, 3]:.6f} {cam[2, 3]:.6f} "
                  f"{q[0]:.7f} {q[1]:.7f} {q[2]:.7f} {q[3]:.7f}")
    header = "# simulated TurtleBot 2 Kinect (test/sim/render_scenario.py), scenario " + name
    dropped = []
    if name in REVISIT_SCENARIOS:
        dropped = dropped_frames(poses, seed)
        keep = np.ones(frames, bool)
        keep[dropped] = False
        assoc = [row for row, k in zip(assoc, keep) if k]
        rgb_list = [row for row, k in zip(rgb_list, keep) if k]
        depth_list = [row for row, k in zip(depth_list, keep) if k]
        write_gyro_odometry(out, traj, frame_times, seed)
        info["dropped_frames"] = len(dropped)
    with open(os.path.join(out, "dropped_frames.txt"), "w") as f:
        f.write("# rendered frames missing from associations.txt (a driver's drops): index stamp\n")
        f.write("".join(f"{i} {frame_times[i]:.6f}\n" for i in dropped))
    for fname, rows, head in (("associations.txt", assoc, "# t_rgb rgb_file t_depth depth_file"),
                              ("rgb.txt", rgb_list, "# timestamp filename"),
                              ("depth.txt", depth_list, "# timestamp filename"),
                              ("groundtruth.txt", gt, "# timestamp tx ty tz qx qy qz qw (camera optical frame)")):
        with open(os.path.join(out, fname), "w") as f:
            f.write(header + "\n" + head + "\n" + "\n".join(rows) + "\n")
    tum.write_dataset_yaml(out, {"name": f"sim_{name}{'_short' if short else ''}", "frames": frames,
                                 "width": sim.WIDTH, "height": sim.HEIGHT, "fx": sim.FX, "fy": sim.FY, "cx": sim.CX,
                                 "cy": sim.CY, "distortion": [0.0] * 5, "depth_scale": 1000.0, "depth_invalid": 0,
                                 "depth_registered_to_rgb": True, "groundtruth": "groundtruth.txt"},
                           header=[f"simulated TurtleBot 2 Kinect v1, scenario {name} (rendered by "
                                   "test/sim/render_scenario.py)"],
                           comments={"groundtruth": "exact: camera optical frame in the world, TUM format"})
    script_t = np.arange(0.0, traj.times[-1] + 1e-9, 1.0 / SCRIPT_RATE)
    base = traj.at(script_t)
    x0, y0, th0 = base[0]
    c, s = math.cos(th0), math.sin(th0)
    with open(os.path.join(out, "base_script.txt"), "w") as f:
        f.write("# t x y theta [s m m rad]: the base relative to its start pose (what kobuki_sim follows)\n")
        for t, (x, y, th) in zip(script_t, base):
            dx, dy = x - x0, y - y0
            f.write(f"{t:.3f} {c * dx + s * dy:.6f} {-s * dx + c * dy:.6f} {th - th0:.7f}\n")
    with open(os.path.join(out, "base_groundtruth.txt"), "w") as f:
        f.write("# timestamp tx ty tz qx qy qz qw (base_footprint in the world)\n")
        for t, (x, y, th) in zip(script_t, base):
            f.write(f"{t:.3f} {x:.6f} {y:.6f} 0.0 0.0 0.0 {math.sin(th / 2):.7f} {math.cos(th / 2):.7f}\n")
    np.save(os.path.join(out, "frame_signatures.npy"), signatures)
    np.save(os.path.join(out, "signature_pixels.npy"), pixels)
    write_colour_signatures(out, pixels)
    info.update({"key": key, "frames": frames, "fps": sim.FPS, "complete": True,
                 "render_s": round(time.time() - started, 1),
                 "ms_per_frame": round((time.time() - started) / frames * 1e3, 1),
                 "scene": scene.name})
    with open(stamp_file, "w") as f:
        json.dump(info, f, indent=1)
    log(f"{out}: {frames} frames in {info['render_s']} s ({info['ms_per_frame']} ms per frame)")
    return info


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("scenario", choices=SCENARIOS)
    parser.add_argument("--out", required=True, help="output TUM directory (created)")
    parser.add_argument("--short", action="store_true",
                        help="the few-second version for the rostests (circuit: one small lap; aliasing: a turn in "
                             "each room)")
    parser.add_argument("--seed", type=int, default=1, help="sensor noise seed")
    parser.add_argument("--jobs", type=int, default=1,
                        help="worker processes for the revisit scenarios (the frames are the same for any count)")
    args = parser.parse_args(argv)
    write_tum(args.out, args.scenario, args.short, args.seed, jobs=args.jobs)
    return 0


if __name__ == "__main__":
    sys.exit(main())
