#!/usr/bin/env python3
"""The test gate: counts test cases in catkin's xunit result files, prints what failed or was skipped, ends
with the line 'N passed, N failed', and exits non-zero unless everything passed.

Failed (each counts in N failed and makes the exit status 1):
  - a test case with <failure> or <error>, or a suite whose failures/errors attributes count more than its
    cases show (a crash reported only in the attributes);
  - a result file that does not parse (catkin_test_results skips those silently);
  - a result file without a single test case (a pytest that collected nothing, a gtest filter that matched
    nothing, a test node that ran no test);
  - no result file at all;
  - with --ci, a skipped test case that the expected-skips file does not list;
  - --extra-failures N (failures found outside the result files, e.g. a test target that did not build).
Skipped cases are counted and listed either way.

Exit status: 0 when nothing failed, 1 otherwise.
"""
import argparse
import fnmatch
import os
import sys
import xml.etree.ElementTree as ET

DEFAULT_EXPECTED_SKIPS = os.path.join(os.path.dirname(os.path.abspath(__file__)), "gate", "expected_skips.txt")


def read_expected_skips(path):
    """Patterns (fnmatch) of '<package>/<result file>::<classname>::<name>', one a line; '#' starts a comment."""
    patterns = []
    if path and os.path.exists(path):
        with open(path, encoding="utf-8") as f:
            for line in f:
                line = line.split("#", 1)[0].strip()
                if line:
                    patterns.append(line)
    return patterns


def leaf_suites(root):
    """The <testsuite> elements that hold test cases (pytest and gtest wrap them in <testsuites>)."""
    suites = [s for s in root.iter("testsuite") if s.find("testcase") is not None]
    if not suites and root.tag == "testsuite":
        suites = [root]
    return suites


def attribute_count(suite, name):
    try:
        return int(suite.get(name, "0"))
    except ValueError:
        return 0


class Count:
    def __init__(self):
        self.passed = 0
        self.failed = []   # (result file, what)
        self.skipped = []  # skip ids: '<package>/<file>::<classname>::<name>'
        self.files = 0

    def add_file(self, results_dir, path):
        self.files += 1
        rel = os.path.relpath(path, results_dir)
        name = os.path.basename(path)
        try:
            root = ET.parse(path).getroot()
        except ET.ParseError as e:
            self.failed.append((rel, "unparsable result file (%s)" % e))
            return
        cases = list(root.iter("testcase"))
        if not cases:
            self.failed.append((rel, "no test case in the result file: the target ran or collected nothing"))
            return
        # A rostest writes a wrapper file (rostest-*.xml, one case per <test> of the launch) beside the
        # results of its test nodes (rosunit-*.xml); its passes would count those tests twice, its failures
        # (a node that never wrote results, a launch that failed) count.
        wrapper = name.startswith("rostest-")
        for suite in leaf_suites(root):
            suite_cases = suite.findall("testcase")
            shown = sum(1 for c in suite_cases if c.find("failure") is not None or c.find("error") is not None)
            reported = attribute_count(suite, "failures") + attribute_count(suite, "errors")
            if reported > shown:
                self.failed.append((rel, "suite %s reports %d failures/errors, its cases show %d"
                                    % (suite.get("name", "?"), reported, shown)))
        for case in cases:
            case_id = "%s::%s" % (case.get("classname", ""), case.get("name", ""))
            problem = case.find("failure")
            if problem is None:
                problem = case.find("error")
            if problem is not None:
                message = " ".join(line.strip() for line in
                                   (problem.get("message") or problem.text or problem.tag).strip().splitlines()[:3])
                self.failed.append((rel, "%s: %s" % (case_id, message[:200])))
            elif wrapper:
                continue
            elif case.find("skipped") is not None or case.get("status") == "notrun":
                self.skipped.append("%s::%s" % (rel, case_id))
            else:
                self.passed += 1


def count(results_dir):
    result = Count()
    for root, dirs, files in os.walk(results_dir):
        dirs.sort()
        for name in sorted(files):
            if name.endswith(".xml"):
                result.add_file(results_dir, os.path.join(root, name))
    return result


def main():
    parser = argparse.ArgumentParser(description="The test gate over catkin's result files.")
    parser.add_argument("results_dir", nargs="?", default=".")
    parser.add_argument("--extra-failures", type=int, default=0,
                        help="failures found outside the result files (e.g. a test target that did not build)")
    parser.add_argument("--ci", action="store_true", default=os.environ.get("CI", "").lower() == "true",
                        help="a skip the expected-skips file does not list is a failure (default: CI=true)")
    parser.add_argument("--expected-skips", default=DEFAULT_EXPECTED_SKIPS,
                        help="file of expected skips (default: test/gate/expected_skips.txt)")
    args = parser.parse_args()

    result = count(args.results_dir) if os.path.isdir(args.results_dir) else Count()
    failures = list(result.failed)
    if result.files == 0:
        failures.append((args.results_dir, "no result files: no test ran"))

    expected = read_expected_skips(args.expected_skips)
    unexpected = [s for s in result.skipped if not any(fnmatch.fnmatchcase(s, p) for p in expected)]
    for skip in result.skipped:
        print("[gate] skipped%s: %s" % ("" if skip not in unexpected else " (unexpected)", skip))
    if args.ci:
        failures += [(s.split("::", 1)[0], "unexpected skip under CI: %s" % s) for s in unexpected]
    for rel, what in failures:
        print("[gate] FAILED: %s: %s" % (rel, what))

    failed = len(failures) + args.extra_failures
    print("%d skipped (%d expected, %d unexpected%s), %d result files"
          % (len(result.skipped), len(result.skipped) - len(unexpected), len(unexpected),
             ", failures under CI" if args.ci else "", result.files))
    # Printed last, alone on its line: CI reads it.
    print("%d passed, %d failed" % (result.passed, failed))
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
