"""Evaluation of a simulated TurtleBot run (sim_robot.launch + sim_recorder.py outputs) against the scenario's
exact ground truth and against the base's gyro odometry, with the thesis's metrics (METHOD.md 11.3, through
kinect_vo_tools: absolute and iterative errors, [1,1,1] rotation metric, 3-sigma rule) and TUM ATE/RPE, plus
the control experiments' end figures: static drift, heading error per turn, end error of the translation.

Plain numpy; no ROS. Used by run_experiments.py and the rostests' checker (test/rostest/sim_check.py).
"""
import json
import math
import os
import sys
from typing import Dict, Optional

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
sys.path.insert(0, os.path.join(HERE, "..", "..", "kinect_vo", "src"))
import sim_scene as sim  # noqa: E402
from kinect_vo_tools import evaluate_report, trajectory_metrics as tm  # noqa: E402

MOUNT = np.eye(4)
MOUNT[:3, :3] = sim.MOUNT_ROTATION
MOUNT[:3, 3] = sim.MOUNT_TRANSLATION


def load(path: str, shift_s: float = 0.0, name: str = "") -> Optional[tm.Trajectory]:
    """A TUM file as a kinect_vo_tools Trajectory with stamps shifted by shift_s; None when it holds no pose."""
    if not os.path.exists(path):
        return None
    with open(path) as f:
        text = f.read()
    try:
        traj = tm.parse_tum_text(text, name=name or os.path.basename(path), warn=lambda m: None)
    except tm.TrajectoryFileError:
        return None
    if shift_s:
        traj = tm.Trajectory(traj.stamps_s + shift_s, traj.positions_m, traj.quaternions_xyzw, traj.name)
    return traj


def crop(traj: Optional[tm.Trajectory], t_from: float, t_to: float) -> Optional[tm.Trajectory]:
    """The poses of traj within [t_from, t_to]; None when fewer than 2 remain."""
    if traj is None:
        return None
    keep = (traj.stamps_s >= t_from) & (traj.stamps_s <= t_to)
    if keep.sum() < 2:
        return None
    return tm.Trajectory(traj.stamps_s[keep], traj.positions_m[keep], traj.quaternions_xyzw[keep], traj.name)


def with_mount(base: tm.Trajectory, name: str) -> tm.Trajectory:
    """Base poses -> camera optical frame poses through the URDF mount."""
    poses = base.poses() @ MOUNT
    quats = np.array([sim.rotation_to_quaternion(p[:3, :3]) for p in poses])
    return tm.Trajectory(base.stamps_s, poses[:, :3, 3], quats, name)


def yaw(poses: np.ndarray) -> np.ndarray:
    """Unwrapped heading of base poses (N, 4, 4) [rad]."""
    return np.unwrap(np.arctan2(poses[:, 1, 0], poses[:, 0, 0]))


def interpolate_base(gt: tm.Trajectory, stamps: np.ndarray) -> np.ndarray:
    """Planar ground-truth base poses (x, y, z = 0, heading) at stamps, as (N, 4, 4)."""
    p = gt.poses()
    th = yaw(p)
    x = np.interp(stamps, gt.stamps_s, p[:, 0, 3])
    y = np.interp(stamps, gt.stamps_s, p[:, 1, 3])
    t = np.interp(stamps, gt.stamps_s, th)
    out = np.tile(np.eye(4), (len(stamps), 1, 1))
    out[:, 0, 0] = np.cos(t)
    out[:, 0, 1] = -np.sin(t)
    out[:, 1, 0] = np.sin(t)
    out[:, 1, 1] = np.cos(t)
    out[:, 0, 3] = x
    out[:, 1, 3] = y
    return out


def rotation_angle_deg(r: np.ndarray) -> float:
    return math.degrees(math.acos(max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))))


def control_figures(est: tm.Trajectory, gt_base: tm.Trajectory, t_from: float, t_to: float,
                    scenario: dict) -> Dict[str, float]:
    """End figures of one base trajectory (VO or odometry) against the true base over [t_from, t_to]:
    the motion from its first to its last pose in that window compared with the true one (no alignment: both
    start at the same pose by construction)."""
    keep = (est.stamps_s >= t_from) & (est.stamps_s <= t_to)
    if keep.sum() < 2:
        return {"poses": int(keep.sum())}
    stamps = est.stamps_s[keep]
    poses = est.poses()[keep]
    truth = interpolate_base(gt_base, stamps)
    rel_est = np.linalg.inv(poses[0]) @ poses[-1]
    rel_gt = np.linalg.inv(truth[0]) @ truth[-1]
    err = np.linalg.inv(rel_gt) @ rel_est
    # Deviation from the true motion at every pose (start-anchored), for the "over the run" maximum.
    anchored = np.linalg.inv(truth[0]) @ truth
    est_anchored = np.linalg.inv(poses[0]) @ poses
    dev_t = np.linalg.norm(est_anchored[:, :3, 3] - anchored[:, :3, 3], axis=1)
    dev_r = np.array([rotation_angle_deg(a[:3, :3].T @ b[:3, :3]) for a, b in zip(anchored, est_anchored)])
    heading_gt = yaw(truth)
    turned_gt = heading_gt[-1] - heading_gt[0]
    # The estimate's turns are counted along the truth: unwrapping its own headings miscounts a turn when the VO
    # keeps up with few frames (more than half a turn between two poses), while its error to the truth changes
    # little from pose to pose.
    heading_offset = np.unwrap(np.angle(np.exp(1j * (yaw(poses) - heading_gt))))
    turned_est = turned_gt + heading_offset[-1] - heading_offset[0]
    figures = {
        "poses": int(keep.sum()),
        "span_s": float(stamps[-1] - stamps[0]),
        "end_translation_error_m": float(np.linalg.norm(err[:3, 3])),
        "end_rotation_error_deg": rotation_angle_deg(err[:3, :3]),
        "max_translation_deviation_m": float(dev_t.max()),
        "max_rotation_deviation_deg": float(dev_r.max()),
        "true_distance_m": float(np.linalg.norm(rel_gt[:3, 3])),
        "true_path_length_m": float(np.sum(np.linalg.norm(np.diff(truth[:, :3, 3], axis=0), axis=1))),
        "turned_true_deg": math.degrees(turned_gt),
        "turned_estimate_deg": math.degrees(turned_est),
        "heading_error_deg": math.degrees(abs(turned_est - turned_gt)),
    }
    lag = time_lag_s(stamps, poses, gt_base)
    if lag is not None:
        figures["time_lag_ms"] = lag * 1e3
    turns = abs(turned_gt) / (2.0 * math.pi)
    if turns >= 0.5:
        figures["turns"] = turns
        figures["heading_error_per_turn_deg"] = figures["heading_error_deg"] / round(turns)
    return figures


def time_lag_s(stamps: np.ndarray, poses: np.ndarray, gt_base: tm.Trajectory,
               max_lag_s: float = 0.25) -> Optional[float]:
    """How late a trajectory's stamps are against the truth [s] (the shift of the truth that best explains the
    poses while moving; positive: a pose is stamped after the moment it shows), or None without motion."""
    start = np.linalg.inv(poses[0]) @ poses
    moving = np.zeros(len(stamps), bool)
    truth0 = interpolate_base(gt_base, stamps)
    speed = np.gradient(truth0[:, :3, 3], stamps, axis=0)
    moving = np.linalg.norm(speed, axis=1) > 0.05
    moving |= np.abs(np.gradient(yaw(truth0), stamps)) > 0.1
    if moving.sum() < 10:
        return None
    best, best_cost = None, np.inf
    for lag in np.arange(-max_lag_s, max_lag_s + 1e-9, 0.002):
        truth = interpolate_base(gt_base, stamps - lag)
        rel = np.linalg.inv(truth[0]) @ truth
        dp = np.linalg.norm(rel[moving, :3, 3] - start[moving, :3, 3], axis=1) / 0.01
        dy = np.angle(np.exp(1j * (yaw(rel)[moving] - yaw(start)[moving]))) / 0.01
        cost = float(np.sum(dp ** 2 + dy ** 2))
        if cost < best_cost:
            best, best_cost = float(lag), cost
    return best


def evaluate_pair(reference: tm.Trajectory, estimate: tm.Trajectory, out_dir: str,
                  with_plots: bool) -> Optional[dict]:
    """kinect_vo_evaluate's metrics (and plots, report.md) of estimate against reference; None if they do not
    associate."""
    try:
        evaluation = tm.evaluate_trajectories(reference, estimate)
    except tm.AssociationError as e:
        return {"error": str(e)}
    metrics = evaluate_report.write_evaluation(evaluation, reference, estimate, out_dir, with_plots=with_plots)
    return metrics


def evaluate_run(dataset: str, run: str, with_plots: bool = True) -> dict:
    """Everything measured on one run; also written to RUN/evaluation.json (and RUN/eval_*/ reports)."""
    with open(os.path.join(dataset, "scenario.json")) as f:
        scenario = json.load(f)
    with open(os.path.join(run, "sync.json")) as f:
        sync = json.load(f)
    result = {"scenario": scenario["scenario"], "short": scenario["short"], "sync": sync}
    origin = sync.get("origin")
    if origin is None:
        result["error"] = "the recorder never identified a camera frame (no time 0)"
        return result
    gt_camera = load(os.path.join(dataset, "groundtruth.txt"), origin, "ground truth (camera)")
    gt_base = load(os.path.join(dataset, "base_groundtruth.txt"), origin, "ground truth (base)")
    vo_camera = load(os.path.join(run, "vo_camera.txt"), 0.0, "VO camera")
    vo_base = load(os.path.join(run, "vo_base.txt"), 0.0, "VO base")
    odom = load(os.path.join(run, "odom_base.txt"), 0.0, "gyro odometry")
    # The experiment: from a second before the robot moves (the static one: from the first frame) to the end.
    t_from = origin + (0.0 if scenario["scenario"] == "static" else scenario["lead_in_s"] - 1.0)
    t_to = origin + scenario["duration_s"]
    result["window_s"] = [t_from - origin, t_to - origin]
    result["vo_status"] = status_counts(os.path.join(run, "status.csv"))
    for key, traj in (("vo", vo_base), ("odometry", odom)):
        result[key] = control_figures(traj, gt_base, t_from, t_to, scenario) if traj is not None else {"poses": 0}
    # The thesis's datasets are the experiment itself: the lead-in (the graph starting) is left out but its last
    # second, so the iterative errors are those of the motion.
    vo_camera = crop(vo_camera, t_from, t_to)
    odom = crop(odom, t_from, t_to)
    pairs = {"vo_vs_groundtruth": (gt_camera, vo_camera),
             "vo_vs_gyro_odometry": (with_mount(odom, "gyro odometry (camera)") if odom else None, vo_camera),
             "gyro_odometry_vs_groundtruth": (gt_camera, with_mount(odom, "gyro odometry (camera)") if odom else None)}
    for key, (reference, estimate) in pairs.items():
        if reference is None or estimate is None:
            result[key] = {"error": "missing trajectory"}
            continue
        metrics = evaluate_pair(reference, estimate, os.path.join(run, "eval_" + key), with_plots)
        result[key] = summarise(metrics)
    with open(os.path.join(run, "evaluation.json"), "w") as f:
        json.dump(result, f, indent=1, default=float)
    return result


def summarise(metrics: Optional[dict]) -> dict:
    """The figures the report quotes from a kinect_vo_evaluate metrics dict."""
    if metrics is None or "error" in metrics:
        return metrics or {"error": "no metrics"}
    prefixes = ("ate_", "rpe_per_second_", "rpe_per_frame_", "absolute_", "iterative_")
    out = {k: v for k, v in metrics.items()
           if k.startswith(prefixes) and isinstance(v, (int, float))}
    out["associated_poses"] = metrics.get("associated_poses")
    return out


def status_counts(path: str) -> dict:
    counts: Dict[str, int] = {}
    dropped = 0
    if not os.path.exists(path):
        return counts
    with open(path) as f:
        next(f, None)
        for line in f:
            fields = line.rstrip("\n").split(",")
            if len(fields) >= 8:
                counts[fields[2]] = counts.get(fields[2], 0) + 1
                dropped = max(dropped, int(fields[7]))
    counts["dropped_frames"] = dropped
    return counts
