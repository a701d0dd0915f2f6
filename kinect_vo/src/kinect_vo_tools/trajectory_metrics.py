"""Trajectory accuracy metrics of an estimated camera trajectory against ground truth.

Everything here is plain numpy and knows nothing of ROS, so it can be tested and used offline.

Conventions:
  * A trajectory is a time series of camera poses T_world_camera in TUM format
    (`t tx ty tz qx qy qz qw`: stamp [s], position [m], unit quaternion x, y, z, w).
  * Poses are 4x4 homogeneous matrices; batches are arrays of shape (N, 4, 4).
  * "GT" is the ground truth (Q in the TUM papers), "EST" the estimate (P).

The ATE and RPE follow the TUM RGB-D benchmark definitions (Sturm et al., IROS 2012): rigid
alignment without scale (Horn / Umeyama closed form), RMSE of the residuals. Stamps are associated
either to the nearest ground truth stamp (default; what evo does) or one-to-one by smallest time
difference first (TUM associate.py); the two differ only next to gaps in the ground truth.
The "thesis" metrics follow the project's METHOD.md: absolute and per-step (iterative) errors,
rotations compared by how they move the vector [1, 1, 1], statistics before and after a 3-sigma
outlier rule.
"""

import math
import os
import sys
from dataclasses import dataclass, field
from typing import Callable, Dict, Optional, Tuple

import numpy as np

#: Default maximum stamp difference for association [s]; the TUM benchmark uses 0.02 s.
DEFAULT_MAX_DT_S = 0.02
#: Default RPE interval of the "per second" variant [s].
DEFAULT_RPE_DELTA_S = 1.0
#: The vector that the thesis rotation metric rotates (never aligned with a principal axis).
ONES_VECTOR = np.array([1.0, 1.0, 1.0])
#: Number of fields of one TUM trajectory line.
TUM_FIELDS_PER_LINE = 8


class TrajectoryFileError(Exception):
    """A trajectory file is missing, unreadable or holds no valid pose."""


class AssociationError(Exception):
    """Too few poses of the estimate could be matched to ground truth stamps."""


def _warn_to_stderr(message: str) -> None:
    """Default warning sink: one line on stderr, so stdout stays clean for the summary."""
    print("warning: " + message, file=sys.stderr)


# --------------------------------------------------------------------------------------------
# Loading
# --------------------------------------------------------------------------------------------

@dataclass
class Trajectory:
    """Poses of one trajectory file, sorted by stamp, plus what loading had to drop.

    Attributes:
      stamps_s: stamps [s], shape (N,), strictly increasing.
      positions_m: positions [m], shape (N, 3).
      quaternions_xyzw: unit quaternions (x, y, z, w), shape (N, 4).
      name: where the poses came from (the file's basename), for messages and reports.
      skipped_malformed_lines: lines that were not 8 numbers or had a zero quaternion.
      skipped_nonfinite_lines: lines with NaN or infinite values.
      dropped_duplicate_stamps: poses dropped because an earlier line had the same stamp.
      was_unsorted: True when the stamps in the file were not monotonic and had to be sorted.
    """

    stamps_s: np.ndarray
    positions_m: np.ndarray
    quaternions_xyzw: np.ndarray
    name: str = ""
    skipped_malformed_lines: int = 0
    skipped_nonfinite_lines: int = 0
    dropped_duplicate_stamps: int = 0
    was_unsorted: bool = False

    def __len__(self) -> int:
        return int(self.stamps_s.shape[0])

    def poses(self) -> np.ndarray:
        """Homogeneous poses T_world_camera, shape (N, 4, 4) [m]."""
        return poses_from_positions_quaternions(self.positions_m, self.quaternions_xyzw)


def _parse_tum_line(line: str) -> Optional[Tuple[float, ...]]:
    """One TUM data line as 8 floats, or None when it is not exactly 8 numbers."""
    fields = line.replace(",", " ").split()
    if len(fields) != TUM_FIELDS_PER_LINE:
        return None
    try:
        return tuple(float(value) for value in fields)
    except ValueError:
        return None


def parse_tum_text(text: str, name: str = "",
                   warn: Callable[[str], None] = _warn_to_stderr) -> Trajectory:
    """Parse TUM trajectory text into a sorted Trajectory.

    `#` comments and blank lines are ignored. Malformed lines (not 8 numbers, zero quaternion)
    and lines with NaN/inf are skipped and counted; one warning summarises each kind. Stamps
    that are out of order are sorted; a repeated stamp keeps its first pose.

    Args:
      text: file content.
      name: label used in warnings.
      warn: sink for warnings (default: stderr).
    Returns:
      the Trajectory (possibly empty).
    """
    rows = []
    malformed_line_numbers = []
    nonfinite_line_numbers = []
    for line_number, raw_line in enumerate(text.splitlines(), start=1):
        line = raw_line.strip()
        if not line or line.startswith("#"):
            continue
        values = _parse_tum_line(line)
        if values is None:
            malformed_line_numbers.append(line_number)
            continue
        if not all(math.isfinite(value) for value in values):
            nonfinite_line_numbers.append(line_number)
            continue
        # A zero quaternion has no rotation; it is as unusable as a garbled line.
        if math.sqrt(sum(value * value for value in values[4:8])) < 1e-9:
            malformed_line_numbers.append(line_number)
            continue
        rows.append(values)

    label = name or "trajectory"
    if malformed_line_numbers:
        warn(f"{label}: skipped {len(malformed_line_numbers)} malformed line(s) "
             f"(first at line {malformed_line_numbers[0]}); expected 't tx ty tz qx qy qz qw'")
    if nonfinite_line_numbers:
        warn(f"{label}: skipped {len(nonfinite_line_numbers)} line(s) with NaN/inf values "
             f"(first at line {nonfinite_line_numbers[0]})")

    data = np.array(rows, dtype=float).reshape(-1, TUM_FIELDS_PER_LINE)
    stamps_s = data[:, 0]
    was_unsorted = bool(np.any(np.diff(stamps_s) < 0))
    if was_unsorted:
        warn(f"{label}: stamps are not monotonic; sorted them")
    # Stable sort keeps the file order among equal stamps, so "first wins" below is well defined.
    data = data[np.argsort(stamps_s, kind="stable")]
    unique_mask = np.ones(len(data), dtype=bool)
    unique_mask[1:] = np.diff(data[:, 0]) > 0
    dropped_duplicates = int(np.count_nonzero(~unique_mask))
    if dropped_duplicates:
        warn(f"{label}: dropped {dropped_duplicates} pose(s) with a repeated stamp")
    data = data[unique_mask]

    quaternions = data[:, 4:8]
    quaternions = quaternions / np.linalg.norm(quaternions, axis=1, keepdims=True)
    return Trajectory(stamps_s=data[:, 0].copy(), positions_m=data[:, 1:4].copy(),
                      quaternions_xyzw=quaternions, name=name,
                      skipped_malformed_lines=len(malformed_line_numbers),
                      skipped_nonfinite_lines=len(nonfinite_line_numbers),
                      dropped_duplicate_stamps=dropped_duplicates, was_unsorted=was_unsorted)


def load_tum_trajectory(path: str, warn: Callable[[str], None] = _warn_to_stderr) -> Trajectory:
    """Load a TUM trajectory file (see parse_tum_text for what is tolerated).

    Args:
      path: file to read.
      warn: sink for warnings about skipped lines (default: stderr).
    Returns:
      the Trajectory, named after the file's basename.
    Raises:
      TrajectoryFileError: the file is missing, unreadable, not text, or has no valid pose.
    """
    name = os.path.basename(path)
    try:
        with open(path, "r", encoding="utf-8", errors="strict") as stream:
            text = stream.read()
    except (OSError, UnicodeDecodeError) as error:
        raise TrajectoryFileError(f"cannot read trajectory file '{path}': {error}") from error
    trajectory = parse_tum_text(text, name=name, warn=warn)
    if len(trajectory) == 0:
        raise TrajectoryFileError(f"trajectory file '{path}' holds no valid pose "
                                  "(expected lines 't tx ty tz qx qy qz qw')")
    return trajectory


# --------------------------------------------------------------------------------------------
# Rotations and poses
# --------------------------------------------------------------------------------------------

def rotation_matrices_from_quaternions(quaternions_xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrices of unit quaternions (x, y, z, w), shape (N, 4) -> (N, 3, 3)."""
    q = np.asarray(quaternions_xyzw, dtype=float).reshape(-1, 4)
    q = q / np.linalg.norm(q, axis=1, keepdims=True)
    x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
    rotations = np.empty((q.shape[0], 3, 3))
    rotations[:, 0, 0] = 1 - 2 * (y * y + z * z)
    rotations[:, 0, 1] = 2 * (x * y - z * w)
    rotations[:, 0, 2] = 2 * (x * z + y * w)
    rotations[:, 1, 0] = 2 * (x * y + z * w)
    rotations[:, 1, 1] = 1 - 2 * (x * x + z * z)
    rotations[:, 1, 2] = 2 * (y * z - x * w)
    rotations[:, 2, 0] = 2 * (x * z - y * w)
    rotations[:, 2, 1] = 2 * (y * z + x * w)
    rotations[:, 2, 2] = 1 - 2 * (x * x + y * y)
    return rotations


def poses_from_positions_quaternions(positions_m: np.ndarray,
                                     quaternions_xyzw: np.ndarray) -> np.ndarray:
    """Homogeneous poses from positions [m] (N, 3) and quaternions (N, 4) -> (N, 4, 4)."""
    positions_m = np.asarray(positions_m, dtype=float).reshape(-1, 3)
    poses = np.tile(np.eye(4), (positions_m.shape[0], 1, 1))
    poses[:, :3, :3] = rotation_matrices_from_quaternions(quaternions_xyzw)
    poses[:, :3, 3] = positions_m
    return poses


def invert_poses(poses: np.ndarray) -> np.ndarray:
    """Inverse of rigid transforms (N, 4, 4) [m], using R^T instead of a general inverse."""
    rotations_t = np.transpose(poses[:, :3, :3], (0, 2, 1))
    inverses = np.tile(np.eye(4), (poses.shape[0], 1, 1))
    inverses[:, :3, :3] = rotations_t
    inverses[:, :3, 3] = -np.einsum("nij,nj->ni", rotations_t, poses[:, :3, 3])
    return inverses


def rotation_angles_deg(rotations: np.ndarray) -> np.ndarray:
    """Rotation angle of each rotation matrix (N, 3, 3) -> (N,) [deg], in [0, 180].

    atan2 of sine and cosine parts instead of arccos((trace - 1) / 2), because arccos loses
    precision near 0 deg, exactly where good odometry lives.
    """
    rotations = np.asarray(rotations, dtype=float).reshape(-1, 3, 3)
    cos_part = np.trace(rotations, axis1=1, axis2=2) - 1.0  # 2 cos(angle)
    sin_vector = np.stack([rotations[:, 2, 1] - rotations[:, 1, 2],
                           rotations[:, 0, 2] - rotations[:, 2, 0],
                           rotations[:, 1, 0] - rotations[:, 0, 1]], axis=1)  # 2 sin(angle) axis
    return np.degrees(np.arctan2(np.linalg.norm(sin_vector, axis=1), cos_part))


def ones_vector_angles_deg(rotations_a: np.ndarray, rotations_b: np.ndarray) -> np.ndarray:
    """Thesis rotation metric: angle between R_a [1,1,1] and R_b [1,1,1], per pair [deg].

    It avoids Euler angles (and their gimbal lock). Note that a difference that is a rotation
    about the [1,1,1] direction itself is invisible to it, so it is a lower bound of the
    true rotation difference.

    Args:
      rotations_a, rotations_b: rotation matrices, shape (N, 3, 3) each.
    Returns:
      angles [deg], shape (N,), in [0, 180].
    """
    rotated_a = np.asarray(rotations_a, dtype=float).reshape(-1, 3, 3) @ ONES_VECTOR
    rotated_b = np.asarray(rotations_b, dtype=float).reshape(-1, 3, 3) @ ONES_VECTOR
    # atan2(|a x b|, a . b) stays accurate for tiny angles, unlike arccos of the dot product.
    cross_norm = np.linalg.norm(np.cross(rotated_a, rotated_b), axis=1)
    dot = np.einsum("ni,ni->n", rotated_a, rotated_b)
    return np.degrees(np.arctan2(cross_norm, dot))


# --------------------------------------------------------------------------------------------
# Association
# --------------------------------------------------------------------------------------------

#: Association rules: "nearest" (each estimate pose to its nearest ground truth stamp; the
#: default, which reproduces evo's published figures) and "one-to-one" (TUM associate.py).
ASSOCIATION_RULES = ("nearest", "one-to-one")
DEFAULT_ASSOCIATION_RULE = "nearest"


def associate_nearest(reference_stamps_s: np.ndarray, query_stamps_s: np.ndarray,
                      max_dt_s: float = DEFAULT_MAX_DT_S) -> Tuple[np.ndarray, np.ndarray]:
    """Match each query stamp to its nearest reference stamp, kept when |dt| <= max_dt_s.

    Every query pose is used at most once, but a reference stamp may serve two query poses;
    that happens only next to a gap in the reference (e.g. motion capture dropouts), where the
    one-to-one rule would drop one of them.

    Args:
      reference_stamps_s: sorted reference (ground truth) stamps [s].
      query_stamps_s: sorted query (estimate) stamps [s].
      max_dt_s: largest accepted |dt| [s].
    Returns:
      (reference_indices, query_indices) of the matches, ordered by query stamp.
    """
    reference = np.asarray(reference_stamps_s, dtype=float)
    query = np.asarray(query_stamps_s, dtype=float)
    if reference.size == 0 or query.size == 0:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    after = np.clip(np.searchsorted(reference, query, side="left"), 0, reference.size - 1)
    before = np.clip(after - 1, 0, reference.size - 1)
    # On a tie the earlier reference stamp wins, which keeps the result deterministic.
    nearest = np.where(np.abs(reference[before] - query) <= np.abs(reference[after] - query),
                       before, after)
    accepted = np.abs(reference[nearest] - query) <= max_dt_s
    return nearest[accepted].astype(int), np.flatnonzero(accepted).astype(int)


def associate_one_to_one(reference_stamps_s: np.ndarray, query_stamps_s: np.ndarray,
                         max_dt_s: float = DEFAULT_MAX_DT_S) -> Tuple[np.ndarray, np.ndarray]:
    """Match stamps one-to-one, smallest time difference first (as TUM's associate.py).

    All pairs with |dt| <= max_dt_s are candidates; they are taken greedily in order of
    increasing |dt| (ties: earlier reference stamp, then earlier query stamp), and a pair is
    skipped when either stamp was already used.

    Args:
      reference_stamps_s: sorted reference (ground truth) stamps [s].
      query_stamps_s: sorted query (estimate) stamps [s].
      max_dt_s: largest accepted |dt| [s].
    Returns:
      (reference_indices, query_indices) of the matches, ordered by query stamp.
    """
    reference = np.asarray(reference_stamps_s, dtype=float)
    query = np.asarray(query_stamps_s, dtype=float)
    # Candidate windows by binary search, so we never build the full N x M difference matrix.
    window_begin = np.searchsorted(reference, query - max_dt_s, side="left")
    window_end = np.searchsorted(reference, query + max_dt_s, side="right")
    window_sizes = window_end - window_begin
    query_candidates = np.repeat(np.arange(query.shape[0]), window_sizes)
    offsets_in_window = (np.arange(window_sizes.sum())
                         - np.repeat(np.cumsum(window_sizes) - window_sizes, window_sizes))
    reference_candidates = np.repeat(window_begin, window_sizes) + offsets_in_window
    abs_dt = np.abs(reference[reference_candidates] - query[query_candidates])
    within = abs_dt <= max_dt_s  # the search's float rounding may admit a hair too much
    reference_candidates = reference_candidates[within]
    query_candidates = query_candidates[within]
    abs_dt = abs_dt[within]

    order = np.lexsort((query_candidates, reference_candidates, abs_dt))
    reference_used = np.zeros(reference.shape[0], dtype=bool)
    query_used = np.zeros(query.shape[0], dtype=bool)
    matches = []
    for candidate in order:
        reference_index = reference_candidates[candidate]
        query_index = query_candidates[candidate]
        if reference_used[reference_index] or query_used[query_index]:
            continue
        reference_used[reference_index] = True
        query_used[query_index] = True
        matches.append((query_index, reference_index))
    matches.sort()
    pairs = np.array(matches, dtype=int).reshape(-1, 2)
    return pairs[:, 1], pairs[:, 0]


def associate_stamps(reference_stamps_s: np.ndarray, query_stamps_s: np.ndarray,
                     max_dt_s: float = DEFAULT_MAX_DT_S,
                     rule: str = DEFAULT_ASSOCIATION_RULE) -> Tuple[np.ndarray, np.ndarray]:
    """Associate query (estimate) stamps with reference (ground truth) stamps by `rule`.

    Args:
      reference_stamps_s, query_stamps_s: sorted stamps [s].
      max_dt_s: largest accepted |dt| [s].
      rule: one of ASSOCIATION_RULES.
    Returns:
      (reference_indices, query_indices), ordered by query stamp.
    """
    if rule == "nearest":
        return associate_nearest(reference_stamps_s, query_stamps_s, max_dt_s)
    if rule == "one-to-one":
        return associate_one_to_one(reference_stamps_s, query_stamps_s, max_dt_s)
    raise ValueError(f"unknown association rule '{rule}'; expected one of {ASSOCIATION_RULES}")


# --------------------------------------------------------------------------------------------
# Alignment and statistics
# --------------------------------------------------------------------------------------------

def align_rigid(source_points_m: np.ndarray,
                target_points_m: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
    """Closed-form rigid alignment (Horn / Umeyama, no scale) of source onto target points.

    Finds R, t minimising sum_i |R s_i + t - d_i|^2; the determinant guard keeps R a proper
    rotation (no reflection) even for degenerate, e.g. planar, point sets.

    Args:
      source_points_m: points to move [m], shape (N, 3), e.g. estimated positions.
      target_points_m: points to reach [m], shape (N, 3), e.g. ground truth positions.
    Returns:
      (rotation (3, 3), translation [m] (3,)).
    """
    source = np.asarray(source_points_m, dtype=float)
    target = np.asarray(target_points_m, dtype=float)
    source_mean = source.mean(axis=0)
    target_mean = target.mean(axis=0)
    cross_covariance = (target - target_mean).T @ (source - source_mean) / source.shape[0]
    u, _, vt = np.linalg.svd(cross_covariance)
    handedness = 1.0 if np.linalg.det(u) * np.linalg.det(vt) > 0 else -1.0
    reflection_guard = np.diag([1.0, 1.0, handedness])
    rotation = u @ reflection_guard @ vt
    translation = target_mean - rotation @ source_mean
    return rotation, translation


def summary_statistics(values: np.ndarray) -> Dict[str, float]:
    """RMSE, mean, median, std (population), min and max of a 1-D sample (NaN when empty)."""
    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {key: float("nan") for key in ("rmse", "mean", "median", "std", "min", "max")}
    return {"rmse": float(np.sqrt(np.mean(values * values))), "mean": float(np.mean(values)),
            "median": float(np.median(values)), "std": float(np.std(values)),
            "min": float(np.min(values)), "max": float(np.max(values))}


@dataclass
class SigmaFilterResult:
    """Mean and std of a sample before and after one pass of the 3-sigma rule.

    std is the population standard deviation (ddof = 0), like the thesis' "standard deviation
    of the errors". Units are those of the sample.
    """

    mean: float
    std: float
    filtered_mean: float
    filtered_std: float
    outlier_count: int
    inlier_mask: np.ndarray = field(repr=False)


def three_sigma_filter(samples: np.ndarray, sigma_factor: float = 3.0) -> SigmaFilterResult:
    """Remove samples farther than sigma_factor std from the mean, once, and recompute.

    Args:
      samples: 1-D sample, any unit.
      sigma_factor: how many standard deviations count as an outlier (3 for the thesis rule).
    Returns:
      SigmaFilterResult (NaN statistics when the sample is empty).
    """
    samples = np.asarray(samples, dtype=float)
    if samples.size == 0:
        nan = float("nan")
        return SigmaFilterResult(nan, nan, nan, nan, 0, np.zeros(0, dtype=bool))
    mean = float(np.mean(samples))
    std = float(np.std(samples))
    inlier_mask = np.abs(samples - mean) <= sigma_factor * std
    inliers = samples[inlier_mask]
    return SigmaFilterResult(mean=mean, std=std, filtered_mean=float(np.mean(inliers)),
                             filtered_std=float(np.std(inliers)),
                             outlier_count=int(np.count_nonzero(~inlier_mask)),
                             inlier_mask=inlier_mask)


# --------------------------------------------------------------------------------------------
# Relative pose error
# --------------------------------------------------------------------------------------------

def frame_delta_pairs(pose_count: int, delta_frames: int = 1) -> np.ndarray:
    """Index pairs (i, i + delta_frames) over a sequence of pose_count poses, shape (K, 2)."""
    first = np.arange(max(pose_count - delta_frames, 0))
    return np.stack([first, first + delta_frames], axis=1).astype(int)


def time_delta_pairs(stamps_s: np.ndarray, delta_s: float = DEFAULT_RPE_DELTA_S) -> np.ndarray:
    """Index pairs (i, j) with t_j the stamp closest to t_i + delta_s, shape (K, 2).

    Pairs are dropped when t_i + delta_s lies after the last stamp (the trajectory ends before
    the interval does) or when the closest stamp is t_i itself (a gap longer than the interval).

    Args:
      stamps_s: sorted stamps [s].
      delta_s: wanted interval [s].
    """
    stamps_s = np.asarray(stamps_s, dtype=float)
    if stamps_s.size < 2:
        return np.zeros((0, 2), dtype=int)
    targets = stamps_s + delta_s
    after = np.clip(np.searchsorted(stamps_s, targets, side="left"), 1, stamps_s.size - 1)
    before = after - 1
    closest = np.where(np.abs(stamps_s[before] - targets) <= np.abs(stamps_s[after] - targets),
                       before, after)
    first = np.arange(stamps_s.size)
    keep = (targets <= stamps_s[-1]) & (closest > first)
    return np.stack([first[keep], closest[keep]], axis=1).astype(int)


@dataclass
class RelativePoseErrors:
    """Relative pose errors of index pairs (i, j) of associated poses.

    Attributes:
      pairs: the (i, j) index pairs, shape (K, 2).
      translation_errors_m: |trans(E_ij)| [m] per pair.
      rotation_errors_deg: angle(E_ij) [deg] per pair.
    """

    pairs: np.ndarray
    translation_errors_m: np.ndarray
    rotation_errors_deg: np.ndarray


def relative_motions(poses: np.ndarray, pairs: np.ndarray) -> np.ndarray:
    """Motions T_i^-1 T_j of pose pairs (i, j), shape (K, 4, 4) [m]."""
    return invert_poses(poses[pairs[:, 0]]) @ poses[pairs[:, 1]]


def relative_pose_errors(gt_poses: np.ndarray, est_poses: np.ndarray,
                         pairs: np.ndarray) -> RelativePoseErrors:
    """TUM RPE: E = (Q_i^-1 Q_j)^-1 (P_i^-1 P_j) for each pair, Q ground truth, P estimate.

    Args:
      gt_poses, est_poses: associated poses, shape (N, 4, 4) each [m].
      pairs: index pairs (i, j) into both, shape (K, 2).
    Returns:
      RelativePoseErrors (empty arrays when there is no pair).
    """
    pairs = np.asarray(pairs, dtype=int).reshape(-1, 2)
    if pairs.shape[0] == 0:
        return RelativePoseErrors(pairs, np.zeros(0), np.zeros(0))
    errors = invert_poses(relative_motions(gt_poses, pairs)) @ relative_motions(est_poses, pairs)
    return RelativePoseErrors(pairs=pairs,
                              translation_errors_m=np.linalg.norm(errors[:, :3, 3], axis=1),
                              rotation_errors_deg=rotation_angles_deg(errors[:, :3, :3]))


# --------------------------------------------------------------------------------------------
# Whole evaluation
# --------------------------------------------------------------------------------------------

@dataclass
class Evaluation:
    """Everything measured on one (ground truth, estimate) pair; arrays follow the association.

    Attributes:
      max_dt_s: association tolerance [s].
      rpe_delta_s: interval of the "per second" RPE [s].
      association_rule: how stamps were associated (see ASSOCIATION_RULES).
      gt_indices, est_indices: indices of the associated poses in each input trajectory.
      stamps_s: estimate stamps of the associated poses [s].
      gt_poses, est_poses: associated poses, (N, 4, 4) [m].
      alignment_rotation, alignment_translation_m: the rigid transform applied to the estimate.
      aligned_est_poses: alignment @ est_poses, (N, 4, 4) [m].
      ate_errors_m: |p_gt - p_est_aligned| per pose [m] (also the thesis absolute translation).
      abs_rotation_errors_deg: [1,1,1] angle between gt and estimate orientations per pose, with the
        estimate's orientation anchored at the first associated pose [deg].
      rpe_per_frame, rpe_per_second: RelativePoseErrors over 1 frame and ~rpe_delta_s.
      iterative_translation_errors_m: |t_gt_step - t_est_step| per consecutive step [m].
      iterative_rotation_errors_deg: [1,1,1] angle between the step rotations [deg].
    """

    max_dt_s: float
    rpe_delta_s: float
    association_rule: str
    gt_indices: np.ndarray
    est_indices: np.ndarray
    stamps_s: np.ndarray
    gt_poses: np.ndarray
    est_poses: np.ndarray
    alignment_rotation: np.ndarray
    alignment_translation_m: np.ndarray
    aligned_est_poses: np.ndarray
    ate_errors_m: np.ndarray
    abs_rotation_errors_deg: np.ndarray
    rpe_per_frame: RelativePoseErrors
    rpe_per_second: RelativePoseErrors
    iterative_translation_errors_m: np.ndarray
    iterative_rotation_errors_deg: np.ndarray

    @property
    def associated_count(self) -> int:
        """Number of associated pose pairs."""
        return int(self.stamps_s.shape[0])

    @property
    def ate(self) -> Dict[str, float]:
        """ATE statistics (rmse, mean, median, std, min, max) [m]."""
        return summary_statistics(self.ate_errors_m)

    def thesis_series(self) -> Dict[str, np.ndarray]:
        """The four thesis error series by name; names end in their unit."""
        return {"absolute_translation_error_m": self.ate_errors_m,
                "absolute_rotation_error_111_deg": self.abs_rotation_errors_deg,
                "iterative_translation_error_m": self.iterative_translation_errors_m,
                "iterative_rotation_error_111_deg": self.iterative_rotation_errors_deg}

    def thesis_filters(self) -> Dict[str, SigmaFilterResult]:
        """3-sigma statistics of each thesis series, keyed like thesis_series()."""
        return {name: three_sigma_filter(series) for name, series in self.thesis_series().items()}


def evaluate_trajectories(ground_truth: Trajectory, estimate: Trajectory,
                          max_dt_s: float = DEFAULT_MAX_DT_S,
                          rpe_delta_s: float = DEFAULT_RPE_DELTA_S,
                          association_rule: str = DEFAULT_ASSOCIATION_RULE) -> Evaluation:
    """Associate, align and measure an estimate against ground truth.

    Args:
      ground_truth, estimate: loaded trajectories.
      max_dt_s: association tolerance [s].
      rpe_delta_s: interval of the "per second" RPE [s].
      association_rule: one of ASSOCIATION_RULES.
    Returns:
      the Evaluation.
    Raises:
      AssociationError: fewer than 2 poses associate (nothing to align or compare).
    """
    gt_indices, est_indices = associate_stamps(ground_truth.stamps_s, estimate.stamps_s,
                                               max_dt_s, association_rule)
    if gt_indices.shape[0] < 2:
        raise AssociationError(
            f"only {gt_indices.shape[0]} pose(s) of '{estimate.name}' associate with "
            f"'{ground_truth.name}' within {max_dt_s:g} s (need at least 2); "
            "check that both files use the same clock, or raise --max-dt")
    gt_poses = ground_truth.poses()[gt_indices]
    est_poses = estimate.poses()[est_indices]
    stamps_s = estimate.stamps_s[est_indices]

    rotation, translation = align_rigid(est_poses[:, :3, 3], gt_poses[:, :3, 3])
    alignment = np.eye(4)
    alignment[:3, :3] = rotation
    alignment[:3, 3] = translation
    aligned_est_poses = alignment @ est_poses
    ate_errors_m = np.linalg.norm(gt_poses[:, :3, 3] - aligned_est_poses[:, :3, 3], axis=1)
    # Orientation is anchored at the first associated pose, as the thesis brings both into one frame by
    # a fixed transform: the position-only ATE fit leaves orientation unconstrained when the camera
    # mostly rotates in place (fr1/rpy), which would put tens of degrees of fit error into this series.
    first_pose_rotation = gt_poses[0, :3, :3] @ est_poses[0, :3, :3].T
    abs_rotation_errors_deg = ones_vector_angles_deg(gt_poses[:, :3, :3],
                                                     first_pose_rotation @ est_poses[:, :3, :3])

    consecutive = frame_delta_pairs(len(stamps_s), 1)
    # Relative motions are expressed in the previous camera frame, so they do not depend on the
    # alignment: using the raw estimate is exact and keeps the iterative errors alignment-free.
    gt_steps = relative_motions(gt_poses, consecutive)
    est_steps = relative_motions(est_poses, consecutive)
    iterative_translation_errors_m = np.linalg.norm(gt_steps[:, :3, 3] - est_steps[:, :3, 3],
                                                    axis=1)
    iterative_rotation_errors_deg = ones_vector_angles_deg(gt_steps[:, :3, :3],
                                                           est_steps[:, :3, :3])

    return Evaluation(
        max_dt_s=max_dt_s, rpe_delta_s=rpe_delta_s, association_rule=association_rule,
        gt_indices=gt_indices,
        est_indices=est_indices, stamps_s=stamps_s, gt_poses=gt_poses, est_poses=est_poses,
        alignment_rotation=rotation, alignment_translation_m=translation,
        aligned_est_poses=aligned_est_poses, ate_errors_m=ate_errors_m,
        abs_rotation_errors_deg=abs_rotation_errors_deg,
        rpe_per_frame=relative_pose_errors(gt_poses, est_poses, consecutive),
        rpe_per_second=relative_pose_errors(gt_poses, est_poses,
                                            time_delta_pairs(stamps_s, rpe_delta_s)),
        iterative_translation_errors_m=iterative_translation_errors_m,
        iterative_rotation_errors_deg=iterative_rotation_errors_deg)
