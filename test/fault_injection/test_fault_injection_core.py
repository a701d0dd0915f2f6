"""CI version of the fault-injection run over the core: every kind of the corpus, built from the first 30 frames of
the sample sequence in bags/, through kinect_vo_offline. No crash, no NaN, no corrupted frame in the map, every
corrupted frame in a state its kind allows, tracking back within the frames and the camera within the distance
of the clean run that its kind allows (fault_report.LIMITS), and no kind missing. The full run:
run_fault_injection.py."""
import os
import sys

import pytest

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import fault_report  # noqa: E402
import make_corpus  # noqa: E402
import run_fault_injection  # noqa: E402


@pytest.fixture(scope="module")
def rows(tmp_path_factory):
    run_fault_injection.runner()  # fails with a clear message when the workspace is not sourced
    work = tmp_path_factory.mktemp("fault_injection")
    rows = run_fault_injection.run_all(make_corpus.SAMPLE_SEQUENCE, 30, str(work))
    table = fault_report.table(rows)
    (work / "table.md").write_text(table)
    print("\n" + table)
    return rows


def test_the_corpus_has_at_least_20_kinds(rows):
    assert len(rows) >= 20, [r["kind"] for r in rows]


def test_every_kind_keeps_its_limits_and_none_is_missing(rows):
    # States allowed, frames to recover and deviation from the clean run (fault_report.LIMITS); a kind of the
    # corpus without limits, or a kind with limits that did not run, fails too.
    bad = fault_report.all_problems(rows, ros=False)
    assert not bad, bad


def limits(row):
    return fault_report.limits_for(row["kind"], row["source_frames"])


def test_single_corrupted_frames_are_followed_by_tracking_within_1_frame(rows):
    singles = [r for r in rows if r["recover"] and limits(r).max_recover is not None]
    assert len(singles) >= 20
    for r in singles:
        assert all(x is not None and x <= 1 for x in r["recover"]), (r["kind"], r["recover"])


def test_the_deviation_from_the_clean_run_is_measured(rows):
    # The deviation limit means nothing when the clean run gave no reference: every kind with a deviation limit
    # has a figure, from tracked frames after its first fault.
    for r in rows:
        if limits(r).max_deviation_mm is not None and not limits(r).may_stay_lost:
            assert r["deviation_mm"] is not None and r["deviation_samples"] > 0, r


def test_unusable_frames_are_lost_or_rejected(rows):
    by_kind = {r["kind"]: r for r in rows}
    for kind in ("depth_all_zero", "depth_all_nan_32f", "depth_out_of_range", "rgb_black", "rgb_saturated"):
        assert set(by_kind[kind]["bad_states"]) == {"LOST"}, (kind, by_kind[kind]["bad_states"])
    assert set(by_kind["size_mismatch"]["bad_states"]) <= {"REJECTED", "SKIPPED"}
    assert by_kind["repeated_frame"]["bad_states"] == {"STATIC": by_kind["repeated_frame"]["bad_frames"]}
