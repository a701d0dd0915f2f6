#!/usr/bin/env python3
"""Fails when two tests of the workspace would write the same result file, or a .test file is not registered.

catkin_test_results and count_results.py read one file per result name: when two tests write the same file,
the later one overwrites the earlier (and `run_tests -j` may run them at the same time), so a failure can
vanish. The result files are:
  - one per catkin test target (gtest, pytest, rostest wrapper, ...): the file named in the target's
    run_tests.py command, read from the CTestTestfile.cmake files catkin writes in the build folder;
  - one per <test> of a rostest: <results>/<package of the .test file>/rosunit-<test-name>.xml (rosunit's
    naming, with the same character replacements).

A .test file below a package's test/ folder that no CMakeLists registers is a suite that silently vanished:
listed always, a failure with --ci (a user's build may leave a part out with a warning, CI may not).

Usage: check_result_names.py BUILD_DIR [--source-root DIR] [--ci]
Exit status 0 when every result name is unique (and, with --ci, every .test file is registered), 1 otherwise.
"""
import argparse
import collections
import os
import re
import sys
import xml.etree.ElementTree as ET

# add_test(...) lines of CTestTestfile.cmake; CMake quotes arguments as "..." or [=[...]=].
RESULT_FILE = re.compile(r'run_tests\.py"\s+"([^"]+\.xml)"')
ROSTEST_PACKAGE = re.compile(r'--package=(\S+)')
ROSTEST_FILE = re.compile(r'\s(/\S+\.test)\b')


def rosunit_file_name(test_name):
    # rosunit.core.xml_results_file: these characters become '_'.
    for c in ' "\'&$!`/\\':
        test_name = test_name.replace(c, '_')
    return 'rosunit-%s.xml' % test_name


def ctest_files(build_dir):
    for root, dirs, files in os.walk(build_dir):
        dirs[:] = [d for d in dirs if d not in ('test_results', 'CMakeFiles')]
        if 'CTestTestfile.cmake' in files:
            yield os.path.join(root, 'CTestTestfile.cmake')


def registered_tests(build_dir):
    """(result file, what writes it) per catkin test target, and (package, .test file) per rostest."""
    targets, rostests = [], []
    for path in ctest_files(build_dir):
        with open(path, encoding='utf-8') as f:
            for line in f:
                if not line.startswith('add_test('):
                    continue
                result = RESULT_FILE.search(line)
                if not result:
                    continue
                name = line[len('add_test('):].split(None, 1)[0].strip('"[]=')
                targets.append((os.path.normpath(result.group(1)), 'target %s' % name))
                package, test_file = ROSTEST_PACKAGE.search(line), ROSTEST_FILE.search(line)
                if package and test_file:
                    rostests.append((package.group(1), test_file.group(1),
                                     os.path.dirname(os.path.dirname(os.path.normpath(result.group(1))))))
    return targets, rostests


def rostest_test_names(test_file):
    """test-name of every <test> in a .test file (roslaunch reads <test> anywhere, also inside <group>)."""
    root = ET.parse(test_file).getroot()
    return [t.get('test-name', '') for t in root.iter('test')]


def unregistered_test_files(source_root, registered):
    registered = {os.path.realpath(p) for p in registered}
    missing = []
    for root, dirs, files in os.walk(source_root, followlinks=False):
        dirs[:] = [d for d in dirs if not d.startswith('.') and d != 'build']
        for name in files:
            path = os.path.join(root, name)
            if name.endswith('.test') and os.sep + 'test' + os.sep in path + os.sep and \
                    os.path.realpath(path) not in registered:
                missing.append(os.path.relpath(path, source_root))
    return sorted(missing)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('build_dir', help='the workspace build folder (holds CTestTestfile.cmake files)')
    parser.add_argument('--source-root', help='also list .test files below it that no CMakeLists registers')
    parser.add_argument('--ci', action='store_true', default=os.environ.get('CI', '').lower() == 'true',
                        help='an unregistered .test file is a failure (default: CI=true)')
    args = parser.parse_args()

    targets, rostests = registered_tests(args.build_dir)
    if not targets:
        print('[gate] FAILED: no test targets found in %s (configured with CATKIN_ENABLE_TESTING=ON?)'
              % args.build_dir)
        return 1
    writers = collections.defaultdict(list)
    for result, what in targets:
        writers[result].append(what)
    problems = 0
    for package, test_file, results_dir in rostests:
        try:
            names = rostest_test_names(test_file)
        except (OSError, ET.ParseError) as e:
            print('[gate] FAILED: cannot read %s: %s' % (test_file, e))
            problems += 1
            continue
        for test_name in names:
            if not test_name or '$(' in test_name:
                print('[gate] FAILED: %s: a <test> without a literal test-name (%r): its result file name is '
                      'unknown before it runs' % (test_file, test_name))
                problems += 1
                continue
            result = os.path.join(results_dir, package, rosunit_file_name(test_name))
            writers[result].append('rostest %s (package %s, test-name "%s")' % (test_file, package, test_name))
    for result, whats in sorted(writers.items()):
        if len(whats) > 1:
            problems += 1
            print('[gate] FAILED: %d tests write the same result file %s:' % (len(whats), result))
            for what in whats:
                print('         %s' % what)
    if args.source_root:
        for path in unregistered_test_files(args.source_root, [t for _, t, _ in rostests]):
            problems += int(args.ci)
            print('[gate] %s: %s is registered by no CMakeLists.txt: its tests never run'
                  % ('FAILED' if args.ci else 'warning', path))
    if problems:
        return 1
    print('[gate] %d result files, all names unique (%d rostests)' % (len(writers), len(rostests)))
    return 0


if __name__ == '__main__':
    sys.exit(main())
