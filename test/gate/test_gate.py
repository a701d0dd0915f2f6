"""The gate's own checks on hand-written result files and build folders with a known answer.

Run: /usr/bin/python3 -m pytest -q test/gate (break_the_gate.sh shows the same on a real workspace).
"""
import os
import subprocess
import sys

import pytest

GATE_DIR = os.path.dirname(os.path.abspath(__file__))
COUNT_RESULTS = os.path.join(os.path.dirname(GATE_DIR), "count_results.py")
CHECK_RESULT_NAMES = os.path.join(GATE_DIR, "check_result_names.py")

GTEST_XML = """<?xml version="1.0" encoding="UTF-8"?>
<testsuites tests="3" failures="{failures}" disabled="0" errors="0" name="AllTests">
  <testsuite name="T" tests="3" failures="{failures}" disabled="0" skipped="{skipped}" errors="0">
    <testcase name="a" status="run" result="completed" classname="T"/>
    <testcase name="b" status="run" result="completed" classname="T">{failure}</testcase>
    <testcase name="c" status="run" result="completed" classname="T">{skip}</testcase>
  </testsuite>
</testsuites>
"""


def gtest_xml(failing=False, skipping=False, failures_attribute=None):
    failures = failures_attribute if failures_attribute is not None else int(failing)
    return GTEST_XML.format(failures=failures, skipped=int(skipping),
                            failure='<failure message="T.cpp:3&#x0A;Expected equality"/>' if failing else "",
                            skip='<skipped message="no /dev/full"/>' if skipping else "")


def write(path, text):
    os.makedirs(os.path.dirname(path), exist_ok=True)
    with open(path, "w", encoding="utf-8") as f:
        f.write(text)


def count_results(results_dir, *args, ci=False):
    env = dict(os.environ, CI="true" if ci else "false")
    done = subprocess.run([sys.executable, COUNT_RESULTS, str(results_dir), *args], env=env,
                          capture_output=True, text=True)
    return done.returncode, done.stdout.strip().splitlines()


def test_all_passed_exits_zero(tmp_path):
    write(str(tmp_path / "pkg" / "gtest-t.xml"), gtest_xml())
    rc, lines = count_results(tmp_path)
    assert (rc, lines[-1]) == (0, "3 passed, 0 failed")


def test_a_failing_case_fails(tmp_path):
    write(str(tmp_path / "pkg" / "gtest-t.xml"), gtest_xml(failing=True))
    rc, lines = count_results(tmp_path)
    assert (rc, lines[-1]) == (1, "2 passed, 1 failed")
    assert any("T::b: T.cpp:3 Expected equality" in line for line in lines)


def test_failures_only_in_the_suite_attributes_fail(tmp_path):
    write(str(tmp_path / "pkg" / "gtest-t.xml"), gtest_xml(failures_attribute=2))
    rc, lines = count_results(tmp_path)
    assert (rc, lines[-1]) == (1, "3 passed, 1 failed")


def test_an_unparsable_file_fails(tmp_path):
    write(str(tmp_path / "pkg" / "gtest-t.xml"), gtest_xml())
    write(str(tmp_path / "pkg" / "gtest-cut.xml"), gtest_xml()[:120])
    rc, lines = count_results(tmp_path)
    assert (rc, lines[-1]) == (1, "3 passed, 1 failed")


def test_a_file_without_cases_fails(tmp_path):
    write(str(tmp_path / "pkg" / "pytest-none.xml"),
          '<testsuites><testsuite name="pytest" errors="0" failures="0" skipped="0" tests="0"/></testsuites>')
    rc, lines = count_results(tmp_path)
    assert (rc, lines[-1]) == (1, "0 passed, 1 failed")


def test_no_result_files_fail(tmp_path):
    rc, lines = count_results(tmp_path)
    assert (rc, lines[-1]) == (1, "0 passed, 1 failed")


def test_extra_failures_fail(tmp_path):
    write(str(tmp_path / "pkg" / "gtest-t.xml"), gtest_xml())
    rc, lines = count_results(tmp_path, "--extra-failures", "1")
    assert (rc, lines[-1]) == (1, "3 passed, 1 failed")


def test_the_passes_of_a_rostest_wrapper_are_not_counted_twice_but_its_failures_are(tmp_path):
    wrapper = '<testsuite tests="1" failures="{n}" errors="0"><testcase classname="r" name="testx">{f}</testcase></testsuite>'
    write(str(tmp_path / "pkg" / "rostest-x.xml"), wrapper.format(n=0, f=""))
    write(str(tmp_path / "pkg" / "rosunit-x.xml"), gtest_xml())
    assert count_results(tmp_path)[1][-1] == "3 passed, 0 failed"
    write(str(tmp_path / "pkg" / "rostest-x.xml"), wrapper.format(n=1, f='<failure message="did not run"/>'))
    assert count_results(tmp_path)[1][-1] == "3 passed, 1 failed"


@pytest.mark.parametrize("listed,ci,expected_rc", [(False, False, 0), (False, True, 1), (True, True, 0)])
def test_a_skip_fails_under_ci_unless_listed(tmp_path, listed, ci, expected_rc):
    write(str(tmp_path / "results" / "pkg" / "gtest-t.xml"), gtest_xml(skipping=True))
    allow = tmp_path / "expected_skips.txt"
    write(str(allow), "# why it is expected\npkg/gtest-t.xml::T::c\n" if listed else "# nothing\n")
    rc, lines = count_results(tmp_path / "results", "--expected-skips", str(allow), ci=ci)
    assert rc == expected_rc
    assert "1 skipped (%d expected, %d unexpected" % (int(listed), int(not listed)) in "\n".join(lines)
    assert lines[-1] == "2 passed, %d failed" % expected_rc


def fake_build(tmp_path, test_names_by_file):
    """A build folder whose CTestTestfile.cmake registers one rostest per .test file, as catkin writes it."""
    src, build = tmp_path / "src", tmp_path / "build"
    results = build / "test_results"
    lines = []
    for rel, names in test_names_by_file.items():
        test_file = src / "pkg" / rel
        write(str(test_file), "<launch>%s</launch>" % "".join(
            '<test test-name="%s" pkg="pkg" type="x.py"/>' % n for n in names))
        flat = rel.replace("/", "_")[:-len(".test")]
        lines.append('add_test(_ctest_pkg_rostest_%s.test "/usr/bin/python3" "/usr/share/catkin/cmake/test/run_tests.py" '
                     '"%s/pkg/rostest-%s.xml" "--return-code" "/usr/bin/python3 /usr/bin/rostest --pkgdir=%s/pkg '
                     '--package=pkg --results-filename %s.xml --results-base-dir \\"%s\\" %s ")\n'
                     % (flat, results, flat, src, flat, results, test_file))
    write(str(build / "pkg" / "CTestTestfile.cmake"), "".join(lines))
    return src, build


def check_result_names(build, *args):
    env = dict(os.environ, CI="false")
    done = subprocess.run([sys.executable, CHECK_RESULT_NAMES, str(build), *args], env=env, capture_output=True,
                          text=True)
    return done.returncode, done.stdout


def test_unique_result_names_pass(tmp_path):
    _, build = fake_build(tmp_path, {"test/ros/a.test": ["ros_a"], "test/driver/a.test": ["driver_a"]})
    assert check_result_names(build)[0] == 0


def test_two_rostests_of_a_package_with_one_test_name_fail(tmp_path):
    _, build = fake_build(tmp_path, {"test/ros/a.test": ["a"], "test/driver/a.test": ["a"]})
    rc, out = check_result_names(build)
    assert rc == 1 and "2 tests write the same result file" in out and "rosunit-a.xml" in out


def test_a_test_file_no_cmake_registers_fails_under_ci(tmp_path):
    src, build = fake_build(tmp_path, {"test/ros/a.test": ["a"]})
    write(str(src / "pkg" / "test" / "ros" / "forgotten.test"), "<launch/>")
    rc, out = check_result_names(build, "--source-root", str(src), "--ci")
    assert rc == 1 and "FAILED: pkg/test/ros/forgotten.test is registered by no CMakeLists.txt" in out
    rc, out = check_result_names(build, "--source-root", str(src))
    assert rc == 0 and "warning: pkg/test/ros/forgotten.test is registered by no CMakeLists.txt" in out


def test_no_test_targets_fail(tmp_path):
    os.makedirs(str(tmp_path / "build"))
    assert check_result_names(tmp_path / "build")[0] == 1
