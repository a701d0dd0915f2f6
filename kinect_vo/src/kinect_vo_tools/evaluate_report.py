"""Writing one trajectory evaluation to disk: metrics.json, report.md and PNG plots.

The numbers come from trajectory_metrics.Evaluation; this module only formats and draws them.
matplotlib is imported lazily with the Agg backend, so a run without plots (and a machine without
a display) never touches a GUI toolkit.
"""

import json
import math
import os
from typing import Dict, List, Optional, Tuple

import numpy as np

from kinect_vo_tools.trajectory_metrics import (Evaluation, Trajectory, rotation_angles_deg,
                                                summary_statistics)

METRICS_FILE = "metrics.json"
REPORT_FILE = "report.md"
ALIGNMENT_DESCRIPTION = ("rigid SE(3) alignment of the estimated positions onto the ground truth "
                         "positions (Horn / Umeyama closed form, no scale)")
ASSOCIATION_DESCRIPTIONS = {
    "nearest": "each estimate pose to its nearest ground truth stamp",
    "one-to-one": "one-to-one, smallest |dt| first (TUM associate.py)",
}
PLOT_FILES = {
    "top_view": "trajectory_top_view.png",
    "projections": "trajectory_xy_xz.png",
    "absolute_errors": "absolute_errors_over_time.png",
    "iterative_histograms": "iterative_error_histograms.png",
}
AXIS_NAMES = ("x", "y", "z")
MM_PER_M = 1000.0


# --------------------------------------------------------------------------------------------
# metrics.json
# --------------------------------------------------------------------------------------------

def _rpe_entries(prefix: str, translation_m: np.ndarray, rotation_deg: np.ndarray,
                 translation_unit: str, rotation_unit: str) -> Dict[str, float]:
    """RMSE and mean of one RPE variant, keyed `<prefix>_<translation|rotation>_<stat>_<unit>`."""
    translation = summary_statistics(translation_m)
    rotation = summary_statistics(rotation_deg)
    return {f"{prefix}_pairs": int(np.asarray(translation_m).size),
            f"{prefix}_translation_rmse_{translation_unit}": translation["rmse"],
            f"{prefix}_translation_mean_{translation_unit}": translation["mean"],
            f"{prefix}_rotation_rmse_{rotation_unit}": rotation["rmse"],
            f"{prefix}_rotation_mean_{rotation_unit}": rotation["mean"]}


def _split_unit(series_name: str) -> Tuple[str, str]:
    """'absolute_translation_error_m' -> ('absolute_translation_error', 'm')."""
    base, unit = series_name.rsplit("_", 1)
    return base, unit


def metrics_dict(evaluation: Evaluation, ground_truth: Trajectory,
                 estimate: Trajectory) -> Dict[str, object]:
    """All figures of an evaluation as a flat dict; every numeric key ends in its unit.

    NaN (e.g. no per-second RPE pair on a trajectory shorter than the interval) stays NaN here
    and becomes null in JSON.
    """
    ate = evaluation.ate
    abs_dt_s = np.abs(ground_truth.stamps_s[evaluation.gt_indices] - evaluation.stamps_s)
    metrics: Dict[str, object] = {
        "ground_truth_file": ground_truth.name,
        "estimate_file": estimate.name,
        "ground_truth_poses_loaded": len(ground_truth),
        "estimate_poses_loaded": len(estimate),
        "ground_truth_lines_skipped": (ground_truth.skipped_malformed_lines
                                       + ground_truth.skipped_nonfinite_lines),
        "estimate_lines_skipped": (estimate.skipped_malformed_lines
                                   + estimate.skipped_nonfinite_lines),
        "association_rule": evaluation.association_rule,
        "association_max_dt_s": evaluation.max_dt_s,
        "associated_poses": evaluation.associated_count,
        "association_mean_abs_dt_s": float(np.mean(abs_dt_s)),
        "association_max_abs_dt_s": float(np.max(abs_dt_s)),
        "alignment": ALIGNMENT_DESCRIPTION,
        "alignment_rotation_matrix": evaluation.alignment_rotation.tolist(),
        "alignment_rotation_angle_deg": float(
            rotation_angles_deg(evaluation.alignment_rotation)[0]),
        "alignment_translation_m": evaluation.alignment_translation_m.tolist(),
    }
    for statistic in ("rmse", "mean", "median", "std", "min", "max"):
        metrics[f"ate_{statistic}_m"] = ate[statistic]
    metrics.update(_rpe_entries("rpe_per_frame", evaluation.rpe_per_frame.translation_errors_m,
                                evaluation.rpe_per_frame.rotation_errors_deg, "m", "deg"))
    metrics["rpe_per_second_delta_s"] = evaluation.rpe_delta_s
    metrics.update(_rpe_entries("rpe_per_second", evaluation.rpe_per_second.translation_errors_m,
                                evaluation.rpe_per_second.rotation_errors_deg, "m_per_s",
                                "deg_per_s"))
    series = evaluation.thesis_series()
    for name, result in evaluation.thesis_filters().items():
        base, unit = _split_unit(name)
        metrics[f"{base}_samples"] = int(series[name].size)
        metrics[f"{base}_mean_{unit}"] = result.mean
        metrics[f"{base}_std_{unit}"] = result.std
        metrics[f"{base}_3sigma_outliers"] = result.outlier_count
        metrics[f"{base}_3sigma_mean_{unit}"] = result.filtered_mean
        metrics[f"{base}_3sigma_std_{unit}"] = result.filtered_std
    return metrics


def _json_ready(value):
    """Replace NaN/inf by None recursively, because JSON has no NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {key: _json_ready(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_ready(item) for item in value]
    return value


def write_metrics_json(metrics: Dict[str, object], out_dir: str) -> str:
    """Write metrics.json into out_dir; returns its path."""
    path = os.path.join(out_dir, METRICS_FILE)
    with open(path, "w", encoding="utf-8") as stream:
        json.dump(_json_ready(metrics), stream, indent=2, allow_nan=False)
        stream.write("\n")
    return path


# --------------------------------------------------------------------------------------------
# Text: summary and report.md
# --------------------------------------------------------------------------------------------

def _fmt(value: Optional[float], digits: int) -> str:
    """Fixed-point number, or 'n/a' for a missing value."""
    if value is None or not math.isfinite(value):
        return "n/a"
    return f"{value:.{digits}f}"


def summary_paragraph(metrics: Dict[str, object]) -> str:
    """One paragraph for stdout: inputs, association, ATE RMSE and RPE per second."""
    return (
        f"Evaluated {metrics['estimate_file']} against {metrics['ground_truth_file']}: "
        f"{metrics['associated_poses']} of {metrics['estimate_poses_loaded']} estimated poses "
        f"associated ({metrics['association_rule']} association, "
        f"|dt| <= {metrics['association_max_dt_s']:g} s). "
        f"After rigid alignment without scale, ATE RMSE {_fmt(metrics['ate_rmse_m'], 4)} m "
        f"(mean {_fmt(metrics['ate_mean_m'], 4)} m, max {_fmt(metrics['ate_max_m'], 4)} m). "
        f"RPE per second over {metrics['rpe_per_second_pairs']} pairs: translation RMSE "
        f"{_fmt(metrics['rpe_per_second_translation_rmse_m_per_s'], 4)} m/s, rotation RMSE "
        f"{_fmt(metrics['rpe_per_second_rotation_rmse_deg_per_s'], 3)} deg/s.")


def _markdown_table(header: List[str], rows: List[List[str]]) -> List[str]:
    """Lines of a GitHub-flavoured markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(row) + " |" for row in rows]
    return lines


def report_markdown(metrics: Dict[str, object], plot_files: Optional[Dict[str, str]]) -> str:
    """The text of report.md: inputs, association, alignment, all figures, links to plots.

    Args:
      metrics: output of metrics_dict.
      plot_files: PNG file names relative to the report (None when plots were skipped).
    """
    m = metrics
    lines = ["# Trajectory evaluation", ""]
    lines += _markdown_table(["input", "file", "poses loaded", "lines skipped"], [
        ["ground truth", f"`{m['ground_truth_file']}`", str(m["ground_truth_poses_loaded"]),
         str(m["ground_truth_lines_skipped"])],
        ["estimate", f"`{m['estimate_file']}`", str(m["estimate_poses_loaded"]),
         str(m["estimate_lines_skipped"])]])
    translation = ", ".join(_fmt(value, 4) for value in m["alignment_translation_m"])
    rule = ASSOCIATION_DESCRIPTIONS.get(m["association_rule"], m["association_rule"])
    lines += ["",
              f"- Association: {rule}, "
              f"|dt| <= {m['association_max_dt_s']:g} s: **{m['associated_poses']} poses** "
              f"(mean |dt| {_fmt(m['association_mean_abs_dt_s'] * MM_PER_M, 2)} ms, "
              f"max {_fmt(m['association_max_abs_dt_s'] * MM_PER_M, 2)} ms).",
              f"- Alignment: {m['alignment']}; "
              f"rotation {_fmt(m['alignment_rotation_angle_deg'], 3)} deg, "
              f"translation ({translation}) m.", ""]

    lines += ["## TUM benchmark metrics", ""]
    lines += _markdown_table(["metric", "pairs", "RMSE", "mean", "median", "std", "min", "max"], [
        ["ATE [m]", str(m["associated_poses"])] + [_fmt(m[f"ate_{s}_m"], 5) for s in
                                                   ("rmse", "mean", "median", "std", "min", "max")],
        ["RPE per frame, translation [m]", str(m["rpe_per_frame_pairs"]),
         _fmt(m["rpe_per_frame_translation_rmse_m"], 5),
         _fmt(m["rpe_per_frame_translation_mean_m"], 5), "", "", "", ""],
        ["RPE per frame, rotation [deg]", str(m["rpe_per_frame_pairs"]),
         _fmt(m["rpe_per_frame_rotation_rmse_deg"], 4),
         _fmt(m["rpe_per_frame_rotation_mean_deg"], 4), "", "", "", ""],
        [f"RPE per second ({m['rpe_per_second_delta_s']:g} s), translation [m/s]",
         str(m["rpe_per_second_pairs"]), _fmt(m["rpe_per_second_translation_rmse_m_per_s"], 5),
         _fmt(m["rpe_per_second_translation_mean_m_per_s"], 5), "", "", "", ""],
        [f"RPE per second ({m['rpe_per_second_delta_s']:g} s), rotation [deg/s]",
         str(m["rpe_per_second_pairs"]), _fmt(m["rpe_per_second_rotation_rmse_deg_per_s"], 4),
         _fmt(m["rpe_per_second_rotation_mean_deg_per_s"], 4), "", "", "", ""]])

    lines += ["", "## Thesis metrics (METHOD.md, evaluation methodology)", "",
              "Absolute errors after the ATE alignment; iterative errors on the relative motion "
              "between consecutive associated poses. Rotations are compared by the angle between "
              "R [1,1,1] of both. 3-sigma: samples farther than 3 std from the mean are removed "
              "once and counted as outliers.", ""]
    thesis_rows = []
    for base, label, unit, digits in (
            ("absolute_translation_error", "absolute translation", "m", 5),
            ("absolute_rotation_error_111", "absolute rotation [1,1,1]", "deg", 4),
            ("iterative_translation_error", "iterative translation", "m", 5),
            ("iterative_rotation_error_111", "iterative rotation [1,1,1]", "deg", 4)):
        thesis_rows.append([f"{label} [{unit}]", str(m[f"{base}_samples"]),
                            _fmt(m[f"{base}_mean_{unit}"], digits),
                            _fmt(m[f"{base}_std_{unit}"], digits),
                            str(m[f"{base}_3sigma_outliers"]),
                            _fmt(m[f"{base}_3sigma_mean_{unit}"], digits),
                            _fmt(m[f"{base}_3sigma_std_{unit}"], digits)])
    lines += _markdown_table(["series", "samples", "mean", "std", "3-sigma outliers",
                              "mean after", "std after"], thesis_rows)

    lines += ["", "## Plots", ""]
    if plot_files:
        titles = {"top_view": "Top view (the two axes of largest ground truth extent)",
                  "projections": "x-y and x-z projections",
                  "absolute_errors": "Absolute errors over time",
                  "iterative_histograms": "Iterative errors with fitted normal curves"}
        lines += [f"- [{titles[key]}]({file_name})" for key, file_name in plot_files.items()]
        lines += [""]
        lines += [f"![{titles[key]}]({file_name})\n" for key, file_name in plot_files.items()]
    else:
        lines += ["Plots were skipped (--no-plots).", ""]
    lines += [f"All figures in machine-readable form: [{METRICS_FILE}]({METRICS_FILE}).", ""]
    return "\n".join(lines)


def write_report_markdown(metrics: Dict[str, object], plot_files: Optional[Dict[str, str]],
                          out_dir: str) -> str:
    """Write report.md into out_dir; returns its path."""
    path = os.path.join(out_dir, REPORT_FILE)
    with open(path, "w", encoding="utf-8") as stream:
        stream.write(report_markdown(metrics, plot_files))
    return path


# --------------------------------------------------------------------------------------------
# Plots
# --------------------------------------------------------------------------------------------

def _pyplot():
    """matplotlib.pyplot on the Agg backend (files only, no display needed)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def largest_extent_axes(positions_m: np.ndarray) -> Tuple[int, int]:
    """Indices (ascending) of the two coordinate axes with the largest extent of positions [m].

    Camera optical frames have y down and z forward, so "top view" is not always x-y.
    """
    extents = np.ptp(np.asarray(positions_m, dtype=float), axis=0)
    first, second = sorted(np.argsort(extents)[::-1][:2])
    return int(first), int(second)


def _plot_plane(axes, gt_m: np.ndarray, est_m: np.ndarray, axis_a: int, axis_b: int) -> None:
    """Ground truth and aligned estimate in the plane of two coordinate axes [m]."""
    axes.plot(gt_m[:, axis_a], gt_m[:, axis_b], color="black", linewidth=1.2, label="ground truth")
    axes.plot(est_m[:, axis_a], est_m[:, axis_b], color="tab:red", linewidth=1.0,
              linestyle="--", label="estimate (aligned)")
    axes.plot(gt_m[0, axis_a], gt_m[0, axis_b], "o", color="tab:green", label="start")
    axes.set_xlabel(f"{AXIS_NAMES[axis_a]} [m]")
    axes.set_ylabel(f"{AXIS_NAMES[axis_b]} [m]")
    axes.set_aspect("equal", adjustable="datalim")
    axes.grid(True, alpha=0.3)


def _plot_top_view(plt, evaluation: Evaluation, title: str, path: str) -> None:
    """Trajectory in the plane of the two axes with the largest ground truth extent."""
    gt_m = evaluation.gt_poses[:, :3, 3]
    est_m = evaluation.aligned_est_poses[:, :3, 3]
    axis_a, axis_b = largest_extent_axes(gt_m)
    figure, axes = plt.subplots(figsize=(7, 6))
    _plot_plane(axes, gt_m, est_m, axis_a, axis_b)
    axes.set_title(f"{title}\ntop view ({AXIS_NAMES[axis_a]}-{AXIS_NAMES[axis_b]}: largest "
                   f"ground truth extent), ATE RMSE {evaluation.ate['rmse']:.4f} m")
    axes.legend(loc="best")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _plot_projections(plt, evaluation: Evaluation, title: str, path: str) -> None:
    """Trajectory in the x-y and x-z planes side by side."""
    gt_m = evaluation.gt_poses[:, :3, 3]
    est_m = evaluation.aligned_est_poses[:, :3, 3]
    figure, (axes_xy, axes_xz) = plt.subplots(1, 2, figsize=(12, 5.5))
    _plot_plane(axes_xy, gt_m, est_m, 0, 1)
    _plot_plane(axes_xz, gt_m, est_m, 0, 2)
    axes_xy.set_title("x-y")
    axes_xz.set_title("x-z")
    axes_xy.legend(loc="best")
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _break_at_gaps(time_s: np.ndarray, values: np.ndarray,
                   gap_factor: float = 5.0) -> Tuple[np.ndarray, np.ndarray]:
    """Insert NaN where consecutive stamps are gap_factor x the median step apart [s].

    So a plotted error curve shows tracking or ground truth dropouts as gaps instead of
    straight lines that look like measurements.
    """
    if time_s.size < 3:
        return time_s, values
    steps_s = np.diff(time_s)
    gap_after = np.flatnonzero(steps_s > gap_factor * np.median(steps_s)) + 1
    return (np.insert(time_s.astype(float), gap_after, np.nan),
            np.insert(values.astype(float), gap_after, np.nan))


def _plot_absolute_errors(plt, evaluation: Evaluation, title: str, path: str) -> None:
    """Absolute translation [mm] and [1,1,1] rotation [deg] errors over time [s]."""
    time_s = evaluation.stamps_s - evaluation.stamps_s[0]
    figure, (axes_t, axes_r) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True)
    axes_t.plot(*_break_at_gaps(time_s, evaluation.ate_errors_m * MM_PER_M), color="tab:blue",
                linewidth=1.0)
    axes_t.axhline(evaluation.ate["rmse"] * MM_PER_M, color="gray", linestyle=":",
                   label=f"RMSE {evaluation.ate['rmse'] * MM_PER_M:.2f} mm")
    axes_t.set_ylabel("translation error [mm]")
    axes_t.legend(loc="upper right")
    axes_t.grid(True, alpha=0.3)
    axes_r.plot(*_break_at_gaps(time_s, evaluation.abs_rotation_errors_deg), color="tab:orange",
                linewidth=1.0)
    axes_r.set_ylabel("rotation error [1,1,1] [deg]")
    axes_r.set_xlabel("time since first associated pose [s]")
    axes_r.grid(True, alpha=0.3)
    figure.suptitle(f"{title}\nabsolute errors after alignment")
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def _plot_histogram_with_normal(axes, samples: np.ndarray, unit: str, label: str) -> None:
    """Density histogram of samples and the normal curve of their mean and std."""
    samples = np.asarray(samples, dtype=float)
    mean = float(np.mean(samples)) if samples.size else float("nan")
    std = float(np.std(samples)) if samples.size else float("nan")
    if samples.size:
        axes.hist(samples, bins=40, density=True, color="tab:blue", alpha=0.6, label="samples")
    if samples.size and std > 0:
        grid = np.linspace(samples.min(), samples.max(), 200)
        density = np.exp(-0.5 * ((grid - mean) / std) ** 2) / (std * math.sqrt(2 * math.pi))
        axes.plot(grid, density, color="tab:red", label="normal fit")
    axes.set_title(f"{label}\nmean {mean:.3f} {unit}, std {std:.3f} {unit}, n = {samples.size}")
    axes.set_xlabel(f"error [{unit}]")
    axes.set_ylabel(f"probability density [1/{unit}]")
    axes.legend(loc="upper right")
    axes.grid(True, alpha=0.3)


def _plot_iterative_histograms(plt, evaluation: Evaluation, title: str, path: str) -> None:
    """Iterative translation [mm] and rotation [deg] errors, before and after 3-sigma filtering."""
    filters = evaluation.thesis_filters()
    rows = (("iterative_translation_error_m", evaluation.iterative_translation_errors_m * MM_PER_M,
             "mm", "iterative translation"),
            ("iterative_rotation_error_111_deg", evaluation.iterative_rotation_errors_deg,
             "deg", "iterative rotation [1,1,1]"))
    figure, axes_grid = plt.subplots(2, 2, figsize=(12, 8.5))
    for (series_name, samples, unit, label), axes_row in zip(rows, axes_grid):
        sigma = filters[series_name]
        _plot_histogram_with_normal(axes_row[0], samples, unit, f"{label}, all samples")
        _plot_histogram_with_normal(axes_row[1], samples[sigma.inlier_mask], unit,
                                    f"{label}, after 3-sigma ({sigma.outlier_count} outliers)")
    figure.suptitle(title)
    figure.tight_layout()
    figure.savefig(path, dpi=120)
    plt.close(figure)


def write_plots(evaluation: Evaluation, metrics: Dict[str, object], out_dir: str) -> Dict[str, str]:
    """Draw all PNGs into out_dir; returns their file names (relative to out_dir) by key."""
    plt = _pyplot()
    title = f"{metrics['estimate_file']} vs {metrics['ground_truth_file']}"
    drawers = {"top_view": _plot_top_view, "projections": _plot_projections,
               "absolute_errors": _plot_absolute_errors,
               "iterative_histograms": _plot_iterative_histograms}
    for key, draw in drawers.items():
        draw(plt, evaluation, title, os.path.join(out_dir, PLOT_FILES[key]))
    return dict(PLOT_FILES)


def write_evaluation(evaluation: Evaluation, ground_truth: Trajectory, estimate: Trajectory,
                     out_dir: str, with_plots: bool = True) -> Dict[str, object]:
    """Write metrics.json, report.md and (optionally) the PNGs into out_dir (created if needed).

    Returns:
      the metrics dict that was written.
    """
    os.makedirs(out_dir, exist_ok=True)
    metrics = metrics_dict(evaluation, ground_truth, estimate)
    plot_files = write_plots(evaluation, metrics, out_dir) if with_plots else None
    write_metrics_json(metrics, out_dir)
    write_report_markdown(metrics, plot_files, out_dir)
    return metrics
