"""The judge of the fault-injection runs fails what it should: planted runs of one kind each (a state its kind does
not allow, a frame without an answer, a slow recovery, a deviation above the limit, a kind without limits, a kind
that did not run) give a problem; a run within its limits gives none. No binaries needed."""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import fault_report  # noqa: E402


def meta(kind, bad_at=(8, 20), frames=200):
    return {"kind": kind, "expect": {"integrate": False},
            "frames": [{"source": i, "stamp": i / 30.0, "bad": i in bad_at} for i in range(frames)]}


def run(kind, states=None, positions=None, clean=None, bad_at=(8, 20)):
    m = meta(kind, bad_at)
    n = len(m["frames"])
    states = states or ["LOST" if f["bad"] else "TRACKING" for f in m["frames"]]
    positions = positions or [(0.0, 0.0, 0.01 * i) for i in range(n)]
    clean = clean or {i: (0.0, 0.0, 0.01 * i) for i in range(n)}
    return fault_report.judge(m, states, positions, [s in ("TRACKING", "RECOVERED") and not f["bad"]
                                                      for s, f in zip(states, m["frames"])], clean)


def test_a_run_within_its_limits_has_no_problem():
    assert fault_report.problems(run("depth_all_zero")) == []


def test_a_state_the_kind_does_not_allow_fails():
    states = ["TRACKING"] * 200  # a frame without depth tracked: impossible, so wrong
    assert any("allowed LOST" in p for p in fault_report.problems(run("depth_all_zero", states)))


def test_a_frame_without_an_answer_fails():
    states = ["LOST" if i in (8, 20) else "TRACKING" for i in range(200)]
    states[15] = fault_report.NO_ANSWER
    assert any(p.startswith("no_answer") for p in fault_report.problems(run("depth_all_zero", states)))


def test_a_slow_recovery_fails():
    states = ["LOST" if i in (8, 9, 10, 20) else "TRACKING" for i in range(200)]  # tracked on the 3rd good frame
    assert any("recovery took 3" in p for p in fault_report.problems(run("depth_all_zero", states)))


def test_a_deviation_above_the_limit_fails_even_for_a_known_limitation():
    limit = fault_report.LIMITS["moving_object_high_contrast"].max_deviation_mm
    positions = [(0.0, 0.0, 0.01 * i + (0.001 * (limit + 5) if i > 10 else 0.0)) for i in range(200)]
    states = ["TRACKING"] * 200
    problems = fault_report.problems(run("moving_object_high_contrast", states, positions))
    assert any("deviation" in p for p in problems), problems
    near = [(0.0, 0.0, 0.01 * i + (0.001 * (limit - 5) if i > 10 else 0.0)) for i in range(200)]
    assert fault_report.problems(run("moving_object_high_contrast", states, near)) == []


def test_a_kind_without_limits_fails():
    assert fault_report.problems(run("a_new_kind")) != []


def test_a_missing_kind_fails():
    rows = [run(k) for k in fault_report.expected_kinds(ros=False) if k != "depth_all_zero"]
    bad = fault_report.all_problems(rows, ros=False)
    assert bad.get("depth_all_zero") == ["missing from the run"]


def test_every_kind_of_the_corpus_has_limits():
    import make_corpus

    class FakeSource:
        def __len__(self):
            return 60

        def rgb(self, i):
            import numpy as np
            return np.zeros((480, 640, 3), np.uint8)

    kinds = set(make_corpus.build_kinds(FakeSource(), 12))
    assert kinds == set(fault_report.LIMITS), kinds ^ set(fault_report.LIMITS)


def test_the_short_source_limits_apply_to_short_sources_only():
    # moving_object 100 mm off the clean run: a known limitation on 30 source frames, a failure on 200.
    def shifted(frames):
        m = meta("moving_object", bad_at=tuple(range(4, 24)), frames=frames)
        m["expect"]["integrate"] = True  # a degraded frame may enter the map
        positions = [(0.0, 0.0, 0.01 * i + (0.1 if i > 4 else 0.0)) for i in range(frames)]
        clean = {i: (0.0, 0.0, 0.01 * i) for i in range(frames)}
        return fault_report.judge(m, ["TRACKING"] * frames, positions, [True] * frames, clean)
    assert fault_report.problems(shifted(30)) == []
    assert any("deviation" in p for p in fault_report.problems(shifted(200)))
