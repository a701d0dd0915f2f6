"""Judging one run of the system on one kind of the fault corpus, and the table over all kinds.

A run is described by, per output frame of the kind: the state the system gave it (TRACKING, STATIC, RECOVERED,
LOST, REJECTED, or SKIPPED for a frame that could not be read), the camera position [m] (None if none was
published) and whether the frame went into the map. Shared by the offline fault run and the rostest."""
import math
import statistics

TRACKED = ("TRACKING", "STATIC", "RECOVERED")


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
    bad = [i for i, f in enumerate(frames) if f["bad"]]
    wrong_state = [i for i in bad if expect["states"] and states[i] not in expect["states"]]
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
        "frames": len(frames),
        "bad_frames": len(bad),
        "crashes": int(crashed),
        "nan_outputs": nan_outputs,
        "wrongly_integrated": len(wrongly_integrated),
        "unexpected_states": len(wrong_state),
        "bad_states": counts,
        "recover": recover,
        "never_recovered": sum(1 for r in recover if r is None),
        "median_recover": statistics.median(finite) if finite else None,
        "max_recover": max(finite) if finite else None,
        "deviation_mm": 1000.0 * max(deviations) if clean_positions else None,
        "median_deviation_mm": 1000.0 * statistics.median(deviations) if clean_positions else None,
    }


def problems(row, max_single_recover=3, max_long_recover=10):
    """What is wrong with one kind's figures (empty: nothing)."""
    out = []
    # A known limitation must still not crash, output NaN or corrupt the map; its tracking quality is only reported.
    keys = ("crashes", "nan_outputs", "wrongly_integrated") if row.get("limitation") else \
        ("crashes", "nan_outputs", "wrongly_integrated", "unexpected_states", "never_recovered")
    for key in keys:
        if row[key]:
            out.append(f"{key} {row[key]}")
    if row.get("limitation"):
        return out
    limit = max_long_recover if row["kind"].startswith("long_loss") else max_single_recover
    if row["max_recover"] is not None and row["max_recover"] > limit:
        out.append(f"recovery took {row['max_recover']} frames (limit {limit})")
    return out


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
