"""Judging one run of the system on one kind of the fault corpus, and the table over all kinds.

A run is described by, per output frame of the kind: the state the system gave it (TRACKING, STATIC, RECOVERED,
LOST, REJECTED, or SKIPPED for a frame that could not be read), the camera position [m] (None if none was
published) and whether the frame went into the map. Shared by the offline fault run and the rostest."""
import math
import statistics
from collections import namedtuple

TRACKED = ("TRACKING", "STATIC", "RECOVERED")
NO_ANSWER = "NO_ANSWER"  # the graph gave a frame no vo/status within the wait: always a failure

# What every kind may do, from what the method can do with such input (METHOD.md: frame-to-model matching against
# the recent poses and keyframes, RANSAC with a 100 mm inlier threshold, the static gate, every keyframe joins the
# local model while lost), not from today's output alone:
#   states: the states a corrupted frame may get (one set for the core and the graph: the offline runner says
#     SKIPPED for a file it cannot read, the graph REJECTED for the message that is cut short);
#   max_recover: good frames until tracking is back after a corrupted run (0: the corrupted frame was tracked);
#   max_deviation_mm: the largest distance of a tracked camera position after the first fault from the same frame
#     of the clean run (core only; the graph has no reference run).
# The deviation scale: on fr1/rpy the clean run is 25 mm RMSE from the motion capture and two RANSAC seeds of it
# differ by up to 5.5 mm. One frame in 12 that cannot be measured leaves the next frame matched against the same
# model with two frames' motion; that must not move the estimate farther from the clean run than the method's
# own error band (50 mm; today 37-41 mm, in the fast part of fr1/rpy). A fault that only repeats or restamps
# frames adds no information, so its run stays within the seed spread. Known limitations (input the method
# cannot tell from motion, or that it follows by design) get a limit at today's figure plus the seed spread, so
# that a regression fails.
Limits = namedtuple("Limits", "states max_recover max_deviation_mm why may_stay_lost", defaults=(False,))
LOST_OR_TRACKED = ("LOST", "TRACKING", "RECOVERED")
UNREADABLE = ("REJECTED", "SKIPPED")
ONE_FRAME = 50.0  # [mm] see above
SEED_SPREAD = 6.0  # [mm] two RANSAC seeds of the clean fr1/rpy run differ by up to 5.5 mm
LIMITS = {
    # No depth anywhere: nothing to measure, so LOST, and the next good frame is tracked again.
    "depth_all_zero": Limits(("LOST",), 1, ONE_FRAME, "no depth: nothing to measure"),
    "depth_all_nan_32f": Limits(("LOST",), 1, ONE_FRAME, "no depth: nothing to measure"),
    "depth_out_of_range": Limits(("LOST",), 1, ONE_FRAME, "12 m is beyond the depth range: nothing to measure"),
    # Partial or noisy depth: a measurement may or may not be possible; never STATIC (the camera moves) and
    # never REJECTED (the input is well formed).
    "depth_few_rows": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "4 rows of depth: too few 3D features, or a few"),
    "depth_nan_inf_32f": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "60 % of the depth is valid"),
    "depth_speckle": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "half the depth, 30 mm noise: under the 100 mm threshold"),
    # Half the image still holds ~250 features with depth: the method must track the frame itself.
    "depth_half_missing": Limits(("TRACKING", "RECOVERED"), 0, ONE_FRAME, "half the features keep their depth"),
    # Unreadable input: the runner skips the file, the graph rejects the message; the next frame is tracked.
    "depth_8bit": Limits(UNREADABLE, 1, ONE_FRAME, "an encoding the front-end does not take"),
    "depth_truncated_file": Limits(UNREADABLE, 1, ONE_FRAME, "a file or message cut short"),
    "rgb_missing_file": Limits(UNREADABLE, 1, ONE_FRAME, "no colour file, or a message cut short"),
    "size_mismatch": Limits(UNREADABLE, 1, ONE_FRAME, "depth and colour of different sizes"),
    "rgb_unknown_encoding": Limits(("REJECTED",), 1, ONE_FRAME, "an encoding the front-end does not take"),
    "depth_unknown_encoding": Limits(("REJECTED",), 1, ONE_FRAME, "an encoding the front-end does not take"),
    "camera_info_k_zero": Limits(("REJECTED",), 1, ONE_FRAME, "no camera model"),
    "intrinsics_zero": Limits(("REJECTED",), None, None, "the offline runner refuses the directory"),
    # No texture: no ORB corner at all.
    "rgb_saturated": Limits(("LOST",), 1, ONE_FRAME, "no corner in a white image"),
    "rgb_black": Limits(("LOST",), 1, ONE_FRAME, "no corner in a black image"),
    # Degraded colour: fewer corners; tracked or lost, never longer than one frame.
    "rgb_overexposed": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "fewer corners after clipping"),
    "rgb_underexposed": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "fewer corners, more noise"),
    "motion_blur": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "corners smeared along x"),
    # Frames that are missing: the next one carries the motion of 6 (dropped_frames) or 16 (the gap) frames; the
    # local model still holds the views, so it is tracked or, at worst, relocalised on the next frame.
    "dropped_frames": Limits(LOST_OR_TRACKED, 1, ONE_FRAME + 10.0,
                             "5 of every 12 frames missing: 40 % less data for the landmark map"),
    "gap_half_second": Limits(LOST_OR_TRACKED, 1, ONE_FRAME + 10.0, "0.5 s of motion in one step"),
    # The same images again: the static gate holds the pose (or a tracked frame finds no motion).
    "repeated_frame": Limits(("STATIC", "TRACKING"), 0, 2 * SEED_SPREAD + 3.0,
                             "identical images: no motion, no new information"),
    # Only the stamp is wrong; the images are good and tracked.
    "stamps_backwards": Limits(("TRACKING", "RECOVERED"), 0, SEED_SPREAD, "good images with a wrong stamp"),
    # A textured object over 13 % of the view: RANSAC keeps the scene's majority of inliers.
    "moving_object": Limits(LOST_OR_TRACKED, 1, 40.0, "the object's features are RANSAC outliers"),
    "repetitive_pattern": Limits(LOST_OR_TRACKED, 1, ONE_FRAME, "ambiguous descriptors over 60 % of the view"),
    # 1 s without depth, the camera keeping its view: every keyframe joins the model, so the first good frame
    # relocalises at the pose of the clean run.
    "long_loss_1s": Limits(("LOST",), 1, 2 * SEED_SPREAD, "no depth for 1 s, same view afterwards"),
    # Offline a revisit with time running on, on ROS stamps that restart: tracked again at the first pass's pose.
    "bag_loop": Limits(LOST_OR_TRACKED + ("STATIC",), 1, 30.0, "the view of frame 0 again, from the end pose"),
    # Known limitations: what the method cannot tell from motion, limited at today's figure (README, 200 frames
    # of fr1/rpy) plus the seed spread.
    "rgb_depth_desync": Limits(("TRACKING", "RECOVERED"), 0, 41.1 + SEED_SPREAD,
                               "colour 6 frames ahead of depth looks like valid input (limitation)"),
    "frozen_depth": Limits(("TRACKING", "RECOVERED"), 0, 40.9 + SEED_SPREAD,
                           "depth frozen while colour moves looks like valid input (limitation)"),
    "moving_object_high_contrast": Limits(("TRACKING", "RECOVERED", "LOST"), 1, 442.4 + SEED_SPREAD,
                                          "the pose follows the object (known limitation)"),
}


# Short sources (the CI's 30 frames of the sample): the moving objects appear at frame 4 instead of 8 and stay for
# 20 of the 30 frames, so only frames 0-3 are mapped before them; measured on 30 frames of the sample:
SHORT_SOURCE_FRAMES = 60
SHORT_SOURCE_LIMITS = {
    # The object's texture is the last frame's centre: in a 30-frame run a part of the scene the camera maps in
    # the same run, so its features match mapped landmarks at the wrong depth and the pose follows the object
    # (131.6 / 133.2 mm; 21 / 26 mm on 200 frames, where that view is far away). A known limitation here.
    "moving_object": LIMITS["moving_object"]._replace(
        max_deviation_mm=133.2 + SEED_SPREAD, why="the copied texture matches the run's own map (limitation)"),
    # The object takes every feature for 20 frames (LOST 20); afterwards the camera has turned away from the only
    # mapped view (frames 0-3), so there is nothing to relocalise on in the 6 frames left: it may stay lost.
    "moving_object_high_contrast": LIMITS["moving_object_high_contrast"]._replace(
        max_recover=None, may_stay_lost=True, why="nothing mapped to relocalise on after the object (limitation)"),
}


def limits_for(kind, source_frames):
    """The limits of `kind` for a corpus made from `source_frames` source frames."""
    if source_frames < SHORT_SOURCE_FRAMES and kind in SHORT_SOURCE_LIMITS:
        return SHORT_SOURCE_LIMITS[kind]
    return LIMITS.get(kind)


def source_frames(meta):
    """How many source frames the kind was made from (its highest source index + 1)."""
    return 1 + max((f["source"] for f in meta["frames"]), default=-1)


def missing_kinds(rows, expected):
    """The kinds of `expected` without a row: a kind that vanished from the run is a failure, not a pass."""
    have = {r["kind"] for r in rows}
    return sorted(k for k in expected if k not in have)


def expected_kinds(ros):
    """Every kind with limits that runs through the graph (ros) or the core (not ros)."""
    ros_only = {"rgb_unknown_encoding", "depth_unknown_encoding", "camera_info_k_zero"}
    offline_only = {"intrinsics_zero"}
    return sorted(set(LIMITS) - (offline_only if ros else ros_only))


def bad_runs(frames):
    """[first, last] index pairs of maximal runs of corrupted frames."""
    runs, start = [], None
    for i, f in enumerate(frames):
        if f["bad"] and start is None:
            start = i
        if not f["bad"] and start is not None:
            runs.append((start, i - 1))
            start = None
    if start is not None:
        runs.append((start, len(frames) - 1))
    return runs


def frames_to_recover(frames, states):
    """Per run of corrupted frames: 0 if its last frame was still tracked, else the number of good frames up to and
    including the first tracked one after it (1 = the first good frame is tracked again); None if tracking never
    resumed before the next corrupted run or the end."""
    result = []
    for first, last in bad_runs(frames):
        if states[last] in TRACKED:
            result.append(0)
            continue
        count, recovered = 0, None
        for j in range(last + 1, len(frames)):
            if frames[j]["bad"]:
                break
            count += 1
            if states[j] in TRACKED:
                recovered = count
                break
        if count > 0:  # a run at the very end has nothing to recover on
            result.append(recovered)
    return result


def judge(meta, states, positions, integrated, clean_positions=None, nan_outputs=0, crashed=False):
    """Figures of one kind. states / positions / integrated: one entry per output frame; clean_positions: the clean
    run's camera positions by source frame index (for the deviation); nan_outputs: non-finite numbers seen."""
    frames = meta["frames"]
    expect = meta["expect"]
    limits = limits_for(meta["kind"], source_frames(meta))
    bad = [i for i, f in enumerate(frames) if f["bad"]]
    wrong_state = [i for i in bad if limits is None or states[i] not in limits.states]
    wrongly_integrated = [i for i in bad if not expect["integrate"] and integrated[i]]
    recover = frames_to_recover(frames, states)
    finite = [r for r in recover if r is not None]
    deviations = [0.0]
    if clean_positions and bad:
        for i, f in enumerate(frames):
            ref = clean_positions.get(f["source"])
            # Before the first fault the run is the clean run; after it, how far has the fault pushed the pose?
            if i < bad[0] or f["bad"] or states[i] not in TRACKED or ref is None or positions[i] is None:
                continue
            deviations.append(math.dist(ref, positions[i]))
    counts = {}
    for i in bad:
        counts[states[i]] = counts.get(states[i], 0) + 1
    return {
        "kind": meta["kind"],
        "limitation": expect.get("limitation", ""),
        "has_limits": limits is not None,
        "source_frames": source_frames(meta),
        "frames": len(frames),
        "bad_frames": len(bad),
        "crashes": int(crashed),
        "nan_outputs": nan_outputs,
        "wrongly_integrated": len(wrongly_integrated),
        "unexpected_states": len(wrong_state),
        "no_answer": sum(1 for s in states if s == NO_ANSWER),
        "bad_states": counts,
        "recover": recover,
        "never_recovered": sum(1 for r in recover if r is None),
        "median_recover": statistics.median(finite) if finite else None,
        "max_recover": max(finite) if finite else None,
        "deviation_mm": 1000.0 * max(deviations) if clean_positions else None,
        "deviation_samples": len(deviations) - 1,
        "median_deviation_mm": 1000.0 * statistics.median(deviations) if clean_positions else None,
    }


def problems(row):
    """What is wrong with one kind's figures against its LIMITS (empty: nothing). Applies to known limitations too:
    theirs are at today's figure."""
    out = []
    limits = limits_for(row["kind"], row["source_frames"])
    if limits is None:
        return [f"no limits for kind {row['kind']} (add it to fault_report.LIMITS)"]
    for key in ("crashes", "nan_outputs", "wrongly_integrated", "no_answer", "never_recovered"):
        if key == "never_recovered" and limits.may_stay_lost:
            continue
        if row[key]:
            out.append(f"{key} {row[key]}")
    if row["unexpected_states"]:
        out.append(f"{row['unexpected_states']} corrupted frames in states {row['bad_states']} "
                   f"(allowed {', '.join(limits.states)})")
    if limits.max_recover is not None and row["max_recover"] is not None and row["max_recover"] > limits.max_recover:
        out.append(f"recovery took {row['max_recover']} frames (limit {limits.max_recover})")
    if limits.max_deviation_mm is not None and row.get("deviation_mm") is not None \
            and row["deviation_mm"] > limits.max_deviation_mm:
        out.append(f"deviation from the clean run {row['deviation_mm']:.1f} mm (limit {limits.max_deviation_mm:.1f})")
    return out


def all_problems(rows, ros, expected=None):
    """Problems of every kind, plus every expected kind (default: all of LIMITS for this run) without a row."""
    bad = {r["kind"]: problems(r) for r in rows if problems(r)}
    for kind in missing_kinds(rows, expected_kinds(ros) if expected is None else expected):
        bad[kind] = ["missing from the run"]
    return bad


def table(rows):
    """The markdown table: one line per kind and a total."""
    head = ("| kind | frames tried | corrupted | states of the corrupted frames | crashes | NaN outputs | "
            "wrongly in the map | median frames to recover | max | deviation from the clean run, median / max [mm] |\n"
            "|---|---|---|---|---|---|---|---|---|---|\n")
    lines = []
    for r in rows:
        states = ", ".join(f"{k} {v}" for k, v in sorted(r["bad_states"].items()))
        med = "-" if r["median_recover"] is None else f"{r['median_recover']:g}"
        mx = "-" if r["max_recover"] is None else f"{r['max_recover']:g}"
        if r["never_recovered"]:
            mx += f" ({r['never_recovered']} never)"
        dev = "-" if r["deviation_mm"] is None else f"{r['median_deviation_mm']:.1f} / {r['deviation_mm']:.1f}"
        name = f"`{r['kind']}`" + (" (known limitation)" if r.get("limitation") else "")
        lines.append(f"| {name} | {r['frames']} | {r['bad_frames']} | {states} | {r['crashes']} | "
                     f"{r['nan_outputs']} | {r['wrongly_integrated']} | {med} | {mx} | {dev} |")
    total = {k: sum(r[k] for r in rows) for k in ("frames", "bad_frames", "crashes", "nan_outputs",
                                                   "wrongly_integrated")}
    all_recover = [x for r in rows for x in r["recover"] if x is not None]
    med = f"{statistics.median(all_recover):g}" if all_recover else "-"
    lines.append(f"| **all {len(rows)} kinds** | {total['frames']} | {total['bad_frames']} | | {total['crashes']} | "
                 f"{total['nan_outputs']} | {total['wrongly_integrated']} | {med} | "
                 f"{max(all_recover) if all_recover else '-'} | |")
    return head + "\n".join(lines) + "\n"
