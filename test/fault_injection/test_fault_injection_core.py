"""CI version of the fault-injection run over the core: every kind of the corpus, built from the first 30 frames of
the sample sequence in bags/, through kinect_vo_offline. No crash, no NaN, no corrupted frame in the map, every
corrupted frame answered as its kind allows, and tracking back within 3 good frames after a single corrupted
frame (10 after the 1 s loss). The full run: run_fault_injection.py."""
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


def test_no_kind_shows_a_problem(rows):
    bad = {r["kind"]: fault_report.problems(r) for r in rows if fault_report.problems(r)}
    assert not bad, bad


def test_single_corrupted_frames_are_followed_by_tracking_within_3_frames(rows):
    singles = [r for r in rows if not r["kind"].startswith("long_loss") and r["recover"] and not r["limitation"]]
    assert singles
    for r in singles:
        assert all(x is not None and x <= 3 for x in r["recover"]), (r["kind"], r["recover"])


def test_unusable_frames_are_lost_or_rejected(rows):
    by_kind = {r["kind"]: r for r in rows}
    for kind in ("depth_all_zero", "depth_all_nan_32f", "depth_out_of_range", "rgb_black", "rgb_saturated"):
        assert set(by_kind[kind]["bad_states"]) == {"LOST"}, (kind, by_kind[kind]["bad_states"])
    assert set(by_kind["size_mismatch"]["bad_states"]) <= {"REJECTED", "SKIPPED"}
    assert by_kind["repeated_frame"]["bad_states"] == {"STATIC": by_kind["repeated_frame"]["bad_frames"]}
