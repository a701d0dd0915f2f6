"""Tests of kinect_vo_tools (trajectory metrics) and of the kinect_vo_evaluate command line.

Run from the repository root: /usr/bin/python3 -m pytest kinect_vo/test/python -q
Tests on published trajectories need the shared data beside the repository (<repo>/../shared)
and are skipped, saying so, when it is not there.
"""

import json
import math
import os
import subprocess
import sys

import numpy as np
import pytest

TEST_DIR = os.path.dirname(os.path.realpath(__file__))
PACKAGE_DIR = os.path.normpath(os.path.join(TEST_DIR, "..", ".."))
sys.path.insert(0, os.path.join(PACKAGE_DIR, "src"))

from kinect_vo_tools import trajectory_metrics as tm  # noqa: E402  (needs the path above)

REPO_ROOT = os.path.dirname(PACKAGE_DIR)
EVO_TEST_DATA = os.path.join(REPO_ROOT, "..", "shared", "data", "trajectories", "evo_test_data")
EVALUATE_SCRIPT = os.path.join(PACKAGE_DIR, "scripts", "kinect_vo_evaluate")

# Under CI the shared data must be there: a missing copy fails instead of skipping silently.
if os.environ.get("CI") == "true" and not os.path.isdir(EVO_TEST_DATA):
    raise RuntimeError(f"CI: shared trajectories missing at {os.path.normpath(EVO_TEST_DATA)}")
needs_shared_data = pytest.mark.skipif(
    not os.path.isdir(EVO_TEST_DATA),
    reason=f"shared trajectories not found at {os.path.normpath(EVO_TEST_DATA)} "
           "(expected <repo>/../shared/data/trajectories/evo_test_data)")

# Published figures of these estimates with 20 ms association (evo's documented results).
FR1_XYZ_GT, FR1_XYZ_EST = "freiburg1_xyz-groundtruth.txt", "freiburg1_xyz-rgbdslam.txt"
FR2_DESK_GT, FR2_DESK_EST = "fr2_desk_groundtruth.txt", "fr2_desk_ORB.txt"
ATE_TOLERANCE_M = 0.0005


def _shared(name):
    return os.path.join(EVO_TEST_DATA, name)


def _evaluate_shared(gt_name, est_name, rule=tm.DEFAULT_ASSOCIATION_RULE):
    quiet = lambda message: None  # noqa: E731  (warnings are tested elsewhere)
    return tm.evaluate_trajectories(tm.load_tum_trajectory(_shared(gt_name), warn=quiet),
                                    tm.load_tum_trajectory(_shared(est_name), warn=quiet),
                                    max_dt_s=0.02, association_rule=rule)


def _rotation_z(angle_rad):
    cos, sin = math.cos(angle_rad), math.sin(angle_rad)
    return np.array([[cos, -sin, 0.0], [sin, cos, 0.0], [0.0, 0.0, 1.0]])


def _rotation_about(axis, angle_rad):
    """Rodrigues' formula, for building test rotations."""
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle_rad) * skew + (1 - math.cos(angle_rad)) * skew @ skew


def _quaternion_xyzw(rotation):
    """Quaternion (x, y, z, w) of a rotation matrix, from its largest component for accuracy."""
    trace = np.trace(rotation)
    diagonal = np.diag(rotation)
    if trace >= diagonal.max():
        w = math.sqrt(1.0 + trace) / 2.0
        return np.array([(rotation[2, 1] - rotation[1, 2]) / (4 * w),
                         (rotation[0, 2] - rotation[2, 0]) / (4 * w),
                         (rotation[1, 0] - rotation[0, 1]) / (4 * w), w])
    i = int(np.argmax(diagonal))
    j, k = (i + 1) % 3, (i + 2) % 3
    quaternion = np.empty(4)
    quaternion[i] = math.sqrt(1.0 + rotation[i, i] - rotation[j, j] - rotation[k, k]) / 2.0
    quaternion[j] = (rotation[j, i] + rotation[i, j]) / (4 * quaternion[i])
    quaternion[k] = (rotation[k, i] + rotation[i, k]) / (4 * quaternion[i])
    quaternion[3] = (rotation[k, j] - rotation[j, k]) / (4 * quaternion[i])
    return quaternion


def _trajectory_from_poses(stamps_s, poses, name):
    return tm.Trajectory(stamps_s=np.asarray(stamps_s, dtype=float),
                         positions_m=poses[:, :3, 3].copy(),
                         quaternions_xyzw=np.array([_quaternion_xyzw(p[:3, :3]) for p in poses]),
                         name=name)


def _wavy_poses(count, seed=7):
    """A smooth, non-planar synthetic camera path with changing orientation, (N, 4, 4) [m]."""
    rng = np.random.default_rng(seed)
    phase = np.linspace(0.0, 2 * math.pi, count)
    poses = np.tile(np.eye(4), (count, 1, 1))
    poses[:, 0, 3] = 1.5 * np.cos(phase)
    poses[:, 1, 3] = 0.8 * np.sin(2 * phase)
    poses[:, 2, 3] = 0.3 * phase + 0.01 * rng.standard_normal(count)
    for index, angle in enumerate(phase):
        poses[index, :3, :3] = _rotation_about([0.2, 1.0, 0.3], 0.5 * math.sin(angle)) @ \
            _rotation_z(0.3 * angle)
    return poses


def _write(path, lines):
    with open(path, "w", encoding="utf-8") as stream:
        stream.write("\n".join(lines) + "\n")


def _run_cli(*arguments):
    return subprocess.run([sys.executable, EVALUATE_SCRIPT, *arguments], capture_output=True,
                          text=True, timeout=60)


# --------------------------------------------------------------------------------------------
# Regression on published trajectories
# --------------------------------------------------------------------------------------------

@needs_shared_data
def test_fr1_xyz_rgbdslam_ate_matches_published_figure():
    evaluation = _evaluate_shared(FR1_XYZ_GT, FR1_XYZ_EST)
    assert evaluation.associated_count == 786
    assert evaluation.ate["rmse"] == pytest.approx(0.0135, abs=ATE_TOLERANCE_M)


@needs_shared_data
def test_fr2_desk_orb_ate_matches_published_figure():
    evaluation = _evaluate_shared(FR2_DESK_GT, FR2_DESK_EST)
    assert evaluation.associated_count == 2225
    assert evaluation.ate["rmse"] == pytest.approx(0.0081, abs=ATE_TOLERANCE_M)


@needs_shared_data
def test_one_to_one_association_drops_the_poses_that_share_a_stamp_across_gt_gaps():
    # fr2/desk ground truth has dropouts of up to 12 s; next to two of them two ORB poses have
    # the same nearest ground truth stamp, so TUM's one-to-one rule keeps 2 poses fewer.
    assert _evaluate_shared(FR2_DESK_GT, FR2_DESK_EST, "one-to-one").associated_count == 2223
    fr1 = _evaluate_shared(FR1_XYZ_GT, FR1_XYZ_EST, "one-to-one")
    assert fr1.associated_count == 786
    assert fr1.ate["rmse"] == pytest.approx(0.0135, abs=ATE_TOLERANCE_M)


# --------------------------------------------------------------------------------------------
# Synthetic cases with known answers
# --------------------------------------------------------------------------------------------

def test_rigidly_transformed_copy_has_zero_ate_and_rpe():
    gt_poses = _wavy_poses(200)
    world_change = np.eye(4)
    world_change[:3, :3] = _rotation_about([1.0, -2.0, 0.5], 1.1)
    world_change[:3, 3] = [3.0, -1.0, 0.7]
    stamps_s = 100.0 + 0.05 * np.arange(200)
    evaluation = tm.evaluate_trajectories(_trajectory_from_poses(stamps_s, gt_poses, "gt"),
                                          _trajectory_from_poses(stamps_s, world_change @ gt_poses,
                                                                 "est"))
    assert evaluation.associated_count == 200
    assert evaluation.ate["rmse"] < 1e-9
    np.testing.assert_allclose(evaluation.alignment_rotation, world_change[:3, :3].T, atol=1e-9)
    for rpe in (evaluation.rpe_per_frame, evaluation.rpe_per_second):
        assert rpe.pairs.shape[0] > 0
        assert np.max(rpe.translation_errors_m) < 1e-9
        assert np.max(rpe.rotation_errors_deg) < 1e-6
    assert np.max(evaluation.abs_rotation_errors_deg) < 1e-6
    assert np.max(evaluation.iterative_rotation_errors_deg) < 1e-6


def test_absolute_rotation_error_is_zero_for_rotation_in_place_with_position_noise():
    # A camera turning in place (fr1/rpy-like): positions carry 2 mm noise only, so a position fit cannot
    # recover the orientation frame; anchoring orientation at the first pose still gives zero error.
    count = 150
    gt_poses = np.stack([np.eye(4) for _ in range(count)])
    for i in range(count):
        gt_poses[i, :3, :3] = _rotation_about([0.2, 1.0, 0.1], 0.02 * i)
    rng = np.random.default_rng(4)
    est_poses = gt_poses.copy()
    est_poses[:, :3, 3] += rng.normal(0.0, 0.002, (count, 3))
    world_change = np.eye(4)
    world_change[:3, :3] = _rotation_about([1.0, 0.0, 0.3], 0.8)
    stamps_s = 0.033 * np.arange(count)
    evaluation = tm.evaluate_trajectories(_trajectory_from_poses(stamps_s, gt_poses, "gt"),
                                          _trajectory_from_poses(stamps_s, world_change @ est_poses, "est"))
    assert np.max(evaluation.abs_rotation_errors_deg) < 1e-6


def test_constant_extra_translation_per_step_gives_known_rpe():
    # GT moves 0.10 m per step along x, the estimate 0.11 m: 0.01 m error per step. At 10 Hz a
    # 1 s interval is 10 steps, so RPE per second is 0.10 m/s; rotations agree exactly.
    step_count, step_s = 50, 0.1
    gt_poses = np.tile(np.eye(4), (step_count, 1, 1))
    gt_poses[:, 0, 3] = 0.10 * np.arange(step_count)
    est_poses = gt_poses.copy()
    est_poses[:, 0, 3] = 0.11 * np.arange(step_count)
    stamps_s = step_s * np.arange(step_count)
    evaluation = tm.evaluate_trajectories(_trajectory_from_poses(stamps_s, gt_poses, "gt"),
                                          _trajectory_from_poses(stamps_s, est_poses, "est"))
    np.testing.assert_allclose(evaluation.rpe_per_frame.translation_errors_m, 0.01, atol=1e-12)
    np.testing.assert_allclose(evaluation.rpe_per_second.translation_errors_m, 0.10, atol=1e-12)
    assert evaluation.rpe_per_second.pairs.shape[0] == step_count - 10
    assert np.all(np.diff(evaluation.rpe_per_second.pairs, axis=1) == 10)
    np.testing.assert_allclose(evaluation.iterative_translation_errors_m, 0.01, atol=1e-12)
    assert np.max(evaluation.rpe_per_frame.rotation_errors_deg) == pytest.approx(0.0, abs=1e-9)


def test_rpe_rotation_is_the_angle_of_the_error_rotation():
    # The estimate turns 1 deg more per step about z than the ground truth.
    gt_poses = np.tile(np.eye(4), (5, 1, 1))
    est_poses = gt_poses.copy()
    for index in range(5):
        gt_poses[index, :3, :3] = _rotation_z(math.radians(10.0 * index))
        est_poses[index, :3, :3] = _rotation_z(math.radians(11.0 * index))
    pairs = tm.frame_delta_pairs(5, 1)
    rpe = tm.relative_pose_errors(gt_poses, est_poses, pairs)
    np.testing.assert_allclose(rpe.rotation_errors_deg, 1.0, atol=1e-9)


def test_ones_vector_metric_of_90_deg_about_z_is_70_53_deg():
    # Rz(90) [1,1,1] = [-1,1,1]; cos = ([1,1,1] . [-1,1,1]) / 3 = 1/3, so acos(1/3) = 70.5288 deg.
    by_hand_deg = math.degrees(math.acos(1.0 / 3.0))
    assert by_hand_deg == pytest.approx(70.528779, abs=1e-6)
    angle = tm.ones_vector_angles_deg(np.eye(3)[None], _rotation_z(math.pi / 2)[None])
    assert angle[0] == pytest.approx(by_hand_deg, abs=1e-9)
    # A rotation about [1,1,1] itself is invisible to the metric (documented limitation).
    about_diagonal = _rotation_about([1.0, 1.0, 1.0], 0.7)
    assert tm.ones_vector_angles_deg(np.eye(3)[None], about_diagonal[None])[0] < 1e-6


def test_small_rotation_angles_keep_their_precision():
    angle = tm.rotation_angles_deg(_rotation_z(math.radians(1e-6))[None])[0]
    assert angle == pytest.approx(1e-6, rel=1e-6)


def test_three_sigma_filter_removes_planted_outlier():
    rng = np.random.default_rng(3)
    samples = np.append(rng.normal(5.0, 0.5, 200), 50.0)
    result = tm.three_sigma_filter(samples)
    assert result.outlier_count == 1
    assert not result.inlier_mask[-1]
    assert result.filtered_mean == pytest.approx(np.mean(samples[:-1]))
    assert result.filtered_std == pytest.approx(np.std(samples[:-1]))
    assert result.std > 2 * result.filtered_std


def test_alignment_recovers_known_rigid_transform():
    rng = np.random.default_rng(5)
    points_m = rng.uniform(-2.0, 2.0, (50, 3))
    rotation = _rotation_about([0.3, 0.4, -1.0], 2.0)
    translation_m = np.array([0.5, -4.0, 1.25])
    found_rotation, found_translation_m = tm.align_rigid(points_m, points_m @ rotation.T
                                                         + translation_m)
    np.testing.assert_allclose(found_rotation, rotation, atol=1e-10)
    np.testing.assert_allclose(found_translation_m, translation_m, atol=1e-10)


def test_association_rules_differ_only_where_two_poses_share_a_stamp():
    gt_stamps_s = np.array([0.00, 0.01, 0.02, 1.00])
    est_stamps_s = np.array([0.004, 0.0145, 0.99, 1.012, 3.0])
    # nearest: 0.004->0.00, 0.0145->0.01, 0.99->1.00, 1.012->1.00 (shared), 3.0 too far.
    gt_nearest, est_nearest = tm.associate_stamps(gt_stamps_s, est_stamps_s, 0.02, "nearest")
    assert gt_nearest.tolist() == [0, 1, 3, 3] and est_nearest.tolist() == [0, 1, 2, 3]
    # one-to-one: 1.00 goes to the closer 0.99 (|dt| 0.010 < 0.012); 1.012 is left without.
    gt_unique, est_unique = tm.associate_stamps(gt_stamps_s, est_stamps_s, 0.02, "one-to-one")
    assert gt_unique.tolist() == [0, 1, 3] and est_unique.tolist() == [0, 1, 2]
    with pytest.raises(ValueError):
        tm.associate_stamps(gt_stamps_s, est_stamps_s, 0.02, "closest")


def test_time_delta_pairs_stop_where_the_trajectory_ends():
    stamps_s = np.arange(0.0, 3.01, 0.5)  # 0, 0.5, ..., 3.0
    pairs = tm.time_delta_pairs(stamps_s, 1.0)
    assert pairs.tolist() == [[0, 2], [1, 3], [2, 4], [3, 5], [4, 6]]


def test_parser_skips_malformed_and_nan_lines_and_sorts():
    warnings = []
    trajectory = tm.parse_tum_text("\n".join([
        "# timestamp tx ty tz qx qy qz qw",
        "",
        "2.0 1 0 0 0 0 0 1",
        "1.0 0 0 0 0 0 0 1",
        "1.5 0.5 0 0 0 0 0",          # 7 fields
        "abc 0 0 0 0 0 0 1",          # not a number
        "1.7 nan 0 0 0 0 0 1",
        "1.8 0 0 0 0 0 0 0",          # zero quaternion
        "3.0 2 0 0 0 0 0 2",          # not unit: normalised
    ]), name="sample.txt", warn=warnings.append)
    assert trajectory.stamps_s.tolist() == [1.0, 2.0, 3.0]
    assert trajectory.skipped_malformed_lines == 3
    assert trajectory.skipped_nonfinite_lines == 1
    assert trajectory.was_unsorted
    np.testing.assert_allclose(trajectory.quaternions_xyzw[-1], [0, 0, 0, 1])
    joined = " ".join(warnings)
    assert "3 malformed" in joined and "1 line(s) with NaN" in joined and "sorted" in joined


def test_too_few_associated_poses_raise():
    gt = _trajectory_from_poses([0.0, 1.0], _wavy_poses(2), "gt")
    est = _trajectory_from_poses([0.5, 5.0], _wavy_poses(2), "est")
    with pytest.raises(tm.AssociationError, match="need at least 2"):
        tm.evaluate_trajectories(gt, est)


# --------------------------------------------------------------------------------------------
# Command line
# --------------------------------------------------------------------------------------------

def test_cli_exits_2_on_missing_file(tmp_path):
    present = tmp_path / "present.txt"
    _write(present, ["0.0 0 0 0 0 0 0 1", "1.0 1 0 0 0 0 0 1"])
    result = _run_cli(str(tmp_path / "missing.txt"), str(present), "--out", str(tmp_path / "o"),
                      "--no-plots")
    assert result.returncode == 2
    assert "missing.txt" in result.stderr
    assert not (tmp_path / "o").exists()


def test_cli_exits_2_when_stamps_do_not_associate(tmp_path):
    gt, est = tmp_path / "gt.txt", tmp_path / "est.txt"
    _write(gt, ["0.0 0 0 0 0 0 0 1", "1.0 1 0 0 0 0 0 1"])
    _write(est, ["10.0 0 0 0 0 0 0 1", "11.0 1 0 0 0 0 0 1", "garbage line"])
    result = _run_cli(str(gt), str(est), "--out", str(tmp_path / "o"), "--no-plots")
    assert result.returncode == 2
    assert "associate" in result.stderr
    assert "1 malformed" in result.stderr


@needs_shared_data
def test_cli_writes_report_metrics_and_plots_for_a_real_pair(tmp_path):
    out_dir = tmp_path / "evaluation"
    result = _run_cli(_shared(FR1_XYZ_GT), _shared(FR1_XYZ_EST), "--out", str(out_dir))
    assert result.returncode == 0, result.stderr
    assert "ATE RMSE 0.0135 m" in result.stdout and "RPE per second" in result.stdout
    metrics = json.loads((out_dir / "metrics.json").read_text())
    assert metrics["associated_poses"] == 786
    assert metrics["ate_rmse_m"] == pytest.approx(0.0135, abs=ATE_TOLERANCE_M)
    for key in ("rpe_per_second_translation_rmse_m_per_s", "rpe_per_second_rotation_rmse_deg_per_s",
                "rpe_per_frame_translation_rmse_m", "absolute_rotation_error_111_3sigma_mean_deg",
                "iterative_translation_error_3sigma_outliers"):
        assert metrics[key] is not None
    report = (out_dir / "report.md").read_text()
    assert FR1_XYZ_EST in report and "786" in report
    pngs = sorted(path.name for path in out_dir.glob("*.png"))
    assert len(pngs) == 4
    for name in pngs:
        assert f"({name})" in report
        assert (out_dir / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------------------------
# Hand-computed cases: a closed-form answer for each metric (independent of the implementation)
# --------------------------------------------------------------------------------------------

def _poses_from(rotations, positions_m):
    poses = np.tile(np.eye(4), (len(rotations), 1, 1))
    poses[:, :3, :3] = rotations
    poses[:, :3, 3] = positions_m
    return poses


def test_rotation_only_drift_gives_known_rpe_ate_and_ones_vector_errors():
    # Camera turning in place about z at 3 deg per frame (30 Hz); the estimate turns 3.1 deg per frame.
    # By hand: RPE per frame = 0.1 deg, per second (30 frames) = 3.0 deg, every translation error 0, ATE 0 (no
    # position ever differs). [1,1,1] angle between Rz(a)[1,1,1] and Rz(b)[1,1,1]: the vectors are
    # (cos a - sin a, sin a + cos a, 1), their dot product 2 cos(a - b) + 1 over |v|^2 = 3, so frame n's absolute
    # error is acos((2 cos(0.1 n deg) + 1) / 3) and the iterative one acos((2 cos 0.1 deg + 1) / 3).
    count = 91
    truth = _poses_from([_rotation_z(math.radians(3.0 * i)) for i in range(count)], np.zeros((count, 3)))
    estimate = _poses_from([_rotation_z(math.radians(3.1 * i)) for i in range(count)], np.zeros((count, 3)))
    stamps_s = np.arange(count) / 30.0
    evaluation = tm.evaluate_trajectories(_trajectory_from_poses(stamps_s, truth, "gt"),
                                          _trajectory_from_poses(stamps_s, estimate, "est"))
    np.testing.assert_allclose(evaluation.rpe_per_frame.rotation_errors_deg, 0.1, atol=1e-9)
    np.testing.assert_allclose(evaluation.rpe_per_second.rotation_errors_deg, 3.0, atol=1e-9)
    assert np.all(np.diff(evaluation.rpe_per_second.pairs, axis=1) == 30)
    assert np.max(evaluation.rpe_per_second.translation_errors_m) < 1e-12
    assert evaluation.ate["rmse"] < 1e-12
    by_hand = np.degrees(np.arccos((2 * np.cos(np.radians(0.1 * np.arange(count))) + 1) / 3))
    np.testing.assert_allclose(evaluation.abs_rotation_errors_deg, by_hand, atol=1e-6)
    np.testing.assert_allclose(evaluation.iterative_rotation_errors_deg,
                               math.degrees(math.acos((2 * math.cos(math.radians(0.1)) + 1) / 3)), atol=1e-6)


def test_heading_drift_at_constant_velocity_gives_the_chord_error():
    # Ground truth drives straight along x at 0.03 m per frame; the estimate drives 0.03 m per frame along its
    # own x but turns 0.2 deg per frame (a yaw drift). Over k frames the estimate's motion is
    # v * sum_{m<k} (cos m e, sin m e) in the first camera's frame, the truth's (k v, 0); the RPE translation is
    # the distance between the two, |sum_m exp(i m e) - k| v, with sum_m exp(i m e) = exp(i (k-1) e / 2)
    # sin(k e / 2) / sin(e / 2), and the RPE rotation is k e.
    count, step_m, drift = 120, 0.03, math.radians(0.2)
    truth_positions = np.zeros((count, 3))
    truth_positions[:, 0] = step_m * np.arange(count)
    truth = _poses_from([np.eye(3)] * count, truth_positions)
    headings = drift * np.arange(count)
    est_positions = np.zeros((count, 3))
    est_positions[1:, 0] = step_m * np.cumsum(np.cos(headings[:-1]))
    est_positions[1:, 1] = step_m * np.cumsum(np.sin(headings[:-1]))
    estimate = _poses_from([_rotation_z(h) for h in headings], est_positions)
    stamps_s = np.arange(count) / 30.0
    evaluation = tm.evaluate_trajectories(_trajectory_from_poses(stamps_s, truth, "gt"),
                                          _trajectory_from_poses(stamps_s, estimate, "est"))
    k = 30
    chord = complex(math.cos((k - 1) * drift / 2), math.sin((k - 1) * drift / 2)) * \
        math.sin(k * drift / 2) / math.sin(drift / 2)
    by_hand_m = abs(chord - k) * step_m
    # For small angles |chord - k| is about e k (k - 1) / 2: 4.55 cm in this second.
    assert by_hand_m == pytest.approx(step_m * drift * k * (k - 1) / 2, rel=1e-3)
    np.testing.assert_allclose(evaluation.rpe_per_second.translation_errors_m, by_hand_m, rtol=1e-9)
    np.testing.assert_allclose(evaluation.rpe_per_second.rotation_errors_deg, 0.2 * k, atol=1e-9)
    # One frame: the step is along the estimate's own x for both, so no translation error at all.
    np.testing.assert_allclose(evaluation.rpe_per_frame.translation_errors_m, 0.0, atol=1e-12)
    np.testing.assert_allclose(evaluation.rpe_per_frame.rotation_errors_deg, 0.2, atol=1e-9)


def test_scale_drift_along_a_line_gives_the_known_ate():
    # The estimate moves 11 mm per frame where the truth moves 10 mm, along one line. The rigid fit (no scale)
    # can only slide the estimate along the line: the residuals are 1 mm * (n - mean n), whose RMSE is
    # 1 mm * sqrt((N^2 - 1) / 12) for n = 0..N-1; for N = 101, 29.155 mm.
    count = 101
    truth_positions = np.zeros((count, 3))
    truth_positions[:, 1] = 0.010 * np.arange(count)
    est_positions = truth_positions * 1.1
    rotations = [np.eye(3)] * count
    stamps_s = 0.1 * np.arange(count)
    truth = _trajectory_from_poses(stamps_s, _poses_from(rotations, truth_positions), "gt")
    estimate = _trajectory_from_poses(stamps_s, _poses_from(rotations, est_positions), "est")
    evaluation = tm.evaluate_trajectories(truth, estimate)
    by_hand_m = 0.001 * math.sqrt((count ** 2 - 1) / 12.0)
    assert by_hand_m == pytest.approx(0.029155, abs=1e-6)
    assert evaluation.ate["rmse"] == pytest.approx(by_hand_m, rel=1e-9)
    assert evaluation.ate["max"] == pytest.approx(0.001 * (count - 1) / 2, rel=1e-9)
    # RPE: 1 mm per frame, 10 mm per second (10 frames at 10 Hz), no rotation.
    np.testing.assert_allclose(evaluation.rpe_per_frame.translation_errors_m, 0.001, rtol=1e-9)
    np.testing.assert_allclose(evaluation.rpe_per_second.translation_errors_m, 0.010, rtol=1e-9)


def test_rpe_per_second_summaries_are_the_rmse_of_the_pairs(tmp_path):
    # Through the command line's metrics.json: a constant error per pair has that error as RMSE, mean and max.
    count = 91
    truth = _poses_from([_rotation_z(math.radians(3.0 * i)) for i in range(count)], np.zeros((count, 3)))
    estimate = _poses_from([_rotation_z(math.radians(3.1 * i)) for i in range(count)], np.zeros((count, 3)))
    stamps_s = 1000.0 + np.arange(count) / 30.0
    for name, poses in (("gt.txt", truth), ("est.txt", estimate)):
        _write(tmp_path / name, [f"{t:.6f} " + " ".join(f"{v:.12f}" for v in
                                                          list(p[:3, 3]) + list(_quaternion_xyzw(p[:3, :3])))
                                 for t, p in zip(stamps_s, poses)])
    result = _run_cli(str(tmp_path / "gt.txt"), str(tmp_path / "est.txt"), "--out", str(tmp_path / "o"), "--no-plots")
    assert result.returncode == 0, result.stderr
    metrics = json.loads((tmp_path / "o" / "metrics.json").read_text())
    assert metrics["rpe_per_second_rotation_rmse_deg_per_s"] == pytest.approx(3.0, abs=1e-6)
    assert metrics["rpe_per_frame_rotation_rmse_deg"] == pytest.approx(0.1, abs=1e-6)
    assert metrics["ate_rmse_m"] == pytest.approx(0.0, abs=1e-9)
