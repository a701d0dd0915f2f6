#!/usr/bin/env python3
"""Counts test cases in catkin's xunit result files and prints the closing line 'N passed, N failed'.

catkin_test_results already decides pass/fail; this gives CI and people one line with the totals.
"""
import os
import argparse
import sys
import xml.etree.ElementTree as ET


def count(results_dir):
    passed = failed = skipped = 0
    for root, _, files in os.walk(results_dir):
        for name in files:
            if not name.endswith(".xml"):
                continue
            try:
                tree = ET.parse(os.path.join(root, name))
            except ET.ParseError:
                failed += 1  # an unreadable result file is a failed run, not a silent pass
                continue
            # A rostest writes a wrapper file (rostest-*.xml, one case for the whole launch) beside the
            # results of its test nodes (rosunit-*.xml); its passes would count those tests twice, its
            # failures (a launch that never ran its nodes) count.
            wrapper = name.startswith("rostest-")
            for case in tree.iter("testcase"):
                if case.find("failure") is not None or case.find("error") is not None:
                    failed += 1
                elif wrapper:
                    continue
                elif case.find("skipped") is not None:
                    skipped += 1
                else:
                    passed += 1
    return passed, failed, skipped


def main():
    parser = argparse.ArgumentParser(description="Counts test cases in catkin's result files.")
    parser.add_argument("results_dir", nargs="?", default=".")
    parser.add_argument("--extra-failures", type=int, default=0,
                        help="failures found outside the result files (e.g. a test target that did not build)")
    args = parser.parse_args()
    passed, failed, skipped = count(args.results_dir)
    failed += args.extra_failures
    if skipped:
        print(f"{skipped} skipped")
    # Printed last, alone on its line: CI reads it.
    print(f"{passed} passed, {failed} failed")


if __name__ == "__main__":
    main()
