#!/usr/bin/env python3
"""Ground-truth loop labels: which poses of a run see the same place again.

    loop_labels.py GROUNDTRUTH [--stamps FILE] [--max-distance 0.5] [--max-angle 30] [--min-gap 3] [--json OUT]

Two camera poses see the same place when their positions are within --max-distance [m] and their view
directions (the optical axes) within --max-angle [deg] (the issue's rule). A pair is a revisit, the thing a loop
closure should find, when in addition the two are more than --min-gap [s] apart and the camera left that place
in between (some pose between them does not see the same place as the first): a robot standing still for a
while revisits nothing. With --stamps (a TUM trajectory or keyframes file: the first number of a line is
taken as its stamp, or the second when there are more than 8 columns, as in `id stamp tx ty tz qx qy qz qw`)
the labels are between those poses (e.g. the back-end's keyframes), else between every ground-truth pose.

No ROS; numpy and kinect_vo_tools (kinect_vo/src) only.
"""
import argparse
import json
import math
import os
import sys
from typing import List, Optional, Sequence, Tuple

import numpy as np

REPO_ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
sys.path.insert(0, os.path.join(REPO_ROOT, "kinect_vo", "src"))
from kinect_vo_tools import trajectory_metrics as tm  # noqa: E402

MAX_DISTANCE_M = 0.5
MAX_ANGLE_DEG = 30.0
MIN_GAP_S = 3.0
MAX_STAMP_DT_S = 0.02   # association of a query stamp with the ground truth, as the ATE's


def view_angles_deg(poses_a: np.ndarray, poses_b: np.ndarray) -> np.ndarray:
    """Angles between the optical axes (z, the third rotation column) of two pose batches, pairwise (A x B)."""
    za = poses_a[:, :3, 2]
    zb = poses_b[:, :3, 2]
    cos = np.clip(za @ zb.T, -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def same_place_matrix(poses: np.ndarray, max_distance_m: float = MAX_DISTANCE_M,
                      max_angle_deg: float = MAX_ANGLE_DEG) -> np.ndarray:
    """(N, N) bool: pose i and pose j see the same place."""
    p = poses[:, :3, 3]
    d = np.linalg.norm(p[:, None, :] - p[None, :, :], axis=2)
    return (d <= max_distance_m) & (view_angles_deg(poses, poses) <= max_angle_deg)


def same_place(pose_a: np.ndarray, pose_b: np.ndarray, max_distance_m: float = MAX_DISTANCE_M,
               max_angle_deg: float = MAX_ANGLE_DEG) -> bool:
    return bool(same_place_matrix(np.stack([pose_a, pose_b]), max_distance_m, max_angle_deg)[0, 1])


def revisit_pairs(stamps: np.ndarray, poses: np.ndarray, max_distance_m: float = MAX_DISTANCE_M,
                  max_angle_deg: float = MAX_ANGLE_DEG, min_gap_s: float = MIN_GAP_S) -> np.ndarray:
    """(K, 2) index pairs (i, j), i < j, of poses that see the same place more than min_gap_s apart, the camera
    having left that place in between. stamps must be increasing."""
    n = len(stamps)
    if n < 2:
        return np.zeros((0, 2), int)
    same = same_place_matrix(poses, max_distance_m, max_angle_deg)
    pairs = []
    for i in range(n - 1):
        # The first later pose that no longer sees pose i's place: the camera has left it from there on.
        away = np.flatnonzero(~same[i, i + 1:])
        if away.size == 0:
            continue
        left = i + 1 + int(away[0])
        later = np.flatnonzero(same[i, left + 1:]) + left + 1
        later = later[stamps[later] - stamps[i] > min_gap_s]
        pairs.extend((i, int(j)) for j in later)
    return np.array(pairs, int).reshape(-1, 2)


class GroundTruth:
    """Ground-truth camera poses by stamp (nearest within MAX_STAMP_DT_S)."""

    def __init__(self, trajectory: tm.Trajectory):
        self.stamps = trajectory.stamps_s
        self.poses = trajectory.poses()

    @classmethod
    def load(cls, path: str, loops: int = 1, loop_span_s: float = 0.0) -> "GroundTruth":
        """The ground truth of a run; loops > 1: of a sequence played `loops` times with its stamps shifted by
        loop_span_s per loop (kinect_vo_offline --loops)."""
        traj = tm.load_tum_trajectory(path, warn=lambda message: None)
        if loops > 1:
            traj = tm.Trajectory(np.concatenate([traj.stamps_s + k * loop_span_s for k in range(loops)]),
                                 np.tile(traj.positions_m, (loops, 1)), np.tile(traj.quaternions_xyzw, (loops, 1)),
                                 name=traj.name)
        return cls(traj)

    def at(self, stamps: Sequence[float]) -> Tuple[np.ndarray, np.ndarray]:
        """Poses (N, 4, 4) at the stamps and a bool mask of the stamps that had a ground-truth pose."""
        stamps = np.asarray(stamps, float)
        index = np.clip(np.searchsorted(self.stamps, stamps), 1, len(self.stamps) - 1)
        before = index - 1
        nearest = np.where(np.abs(self.stamps[before] - stamps) <= np.abs(self.stamps[index] - stamps), before, index)
        ok = np.abs(self.stamps[nearest] - stamps) <= MAX_STAMP_DT_S
        return self.poses[nearest], ok


def read_stamps(path: str) -> List[float]:
    """Stamps of a TUM trajectory (stamp first) or of a keyframes file (`id stamp pose...`, 9 columns or more;
    a CSV with a header naming a 'stamp' column works too)."""
    stamps = []
    column: Optional[int] = None
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            fields = line.replace(",", " ").split()
            if column is None and any(not _is_number(x) for x in fields):
                names = [x.lower() for x in fields]
                column = next((k for k, x in enumerate(names) if "stamp" in x), None)
                continue
            if column is None:
                column = 1 if len(fields) > 8 else 0
            stamps.append(float(fields[column]))
    return stamps


def _is_number(text: str) -> bool:
    try:
        float(text)
        return True
    except ValueError:
        return False


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("groundtruth")
    parser.add_argument("--stamps", help="label between these poses' stamps (default: every ground-truth pose)")
    parser.add_argument("--max-distance", type=float, default=MAX_DISTANCE_M)
    parser.add_argument("--max-angle", type=float, default=MAX_ANGLE_DEG)
    parser.add_argument("--min-gap", type=float, default=MIN_GAP_S)
    parser.add_argument("--json", help="write the pairs (stamps) here")
    args = parser.parse_args(argv)
    gt = GroundTruth.load(args.groundtruth)
    if args.stamps:
        stamps = np.array(read_stamps(args.stamps))
        poses, ok = gt.at(stamps)
        stamps, poses = stamps[ok], poses[ok]
    else:
        stamps, poses = gt.stamps, gt.poses
    pairs = revisit_pairs(stamps, poses, args.max_distance, args.max_angle, args.min_gap)
    revisiting = len(set(pairs[:, 1].tolist()))
    print(f"{len(stamps)} poses, {len(pairs)} revisit pairs, {revisiting} poses revisit an earlier place")
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"rule": {"max_distance_m": args.max_distance, "max_angle_deg": args.max_angle,
                                "min_gap_s": args.min_gap},
                       "pairs": [[float(stamps[i]), float(stamps[j])] for i, j in pairs]}, f)
    return 0


if __name__ == "__main__":
    sys.exit(main())
