#!/usr/bin/env bash
# Builds the libFuzzer target on the packet finder and parsers (a standalone clang++ compile of the
# core sources, not via catkin) and runs it for a number of executions.
#
#   fuzz_packet_parser.sh [RUNS] [--junit FILE]
#
# (FUZZ_JUNIT=FILE in the environment does the same as --junit FILE.)
# RUNS defaults to 1000000. The script prints "fuzz executions: N" and exits non-zero on a crash,
# a sanitizer report, or fewer executions than asked for. Environment: CXX (default clang++),
# FUZZ_WORK_DIR (build and corpus directory; default a fresh temporary one), FUZZ_SEED (default 1).
set -euo pipefail

PKG_DIR="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUNS=1000000
JUNIT="${FUZZ_JUNIT:-}"
while [ $# -gt 0 ]; do
  case "$1" in
    --junit) JUNIT="$2"; shift 2 ;;
    *) RUNS="$1"; shift ;;
  esac
done
CXX="${CXX:-clang++}"
WORK="${FUZZ_WORK_DIR:-$(mktemp -d)}"
mkdir -p "$WORK/corpus"

write_junit() {  # name failures message
  [ -n "$JUNIT" ] || return 0
  mkdir -p "$(dirname "$JUNIT")"
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo "<testsuite name=\"fuzz_packet_parser\" tests=\"1\" failures=\"$2\" errors=\"0\">"
    echo "  <testcase classname=\"kobuki_bridge.fuzz\" name=\"$1\">"
    [ "$2" = "0" ] || echo "    <failure message=\"$3\"/>"
    echo "  </testcase>"
    echo "</testsuite>"
  } > "$JUNIT"
}

if ! command -v "$CXX" > /dev/null; then
  write_junit "packet_parser_${RUNS}_runs" 1 "$CXX not found (apt-get install clang libclang-rt-14-dev)"
  echo "fuzz: $CXX not found (Debian: clang, libclang-rt-14-dev)" >&2
  exit 2
fi

"$CXX" -std=c++17 -O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer,address,undefined \
  -fno-sanitize-recover=undefined -I "$PKG_DIR/include" \
  "$PKG_DIR/src/core/payloads.cpp" "$PKG_DIR/src/core/packet.cpp" "$PKG_DIR/src/core/packet_finder.cpp" \
  "$PKG_DIR/src/core/odometry.cpp" "$PKG_DIR/test/fuzz/packet_parser_fuzzer.cpp" \
  -o "$WORK/packet_parser_fuzzer"

# Seed corpus: real feedback packets (basic sensors + inertial, version replies) and a command.
printf '\x00\xaa\x55\x24\x01\x0f\x10\x27\x00\x00\x00\xe8\x03\xe8\x03\x00\x00\x00\x00\xa0\x00\x04\x07\x28\x23\x10\x00\x00\x00\x00\x0d\x08\x03\x03\x01\x00\x02\x00\x03\x00\xa0\xaa\x55\x15\x01\x0f\x10\x27\x00\x00\x00\xe8\x03\xe8\x03\x00\x00\x00\x00\xa0\x00\xc8\x02\xaa\x55\xb9' > "$WORK/corpus/feedback"
printf '\x85\xaa\x55\x1a\x0a\x04\x04\x00\x01\x00\x0b\x04\x00\x02\x01\x00\x13\x0c\x00\x01\x02\x03\x04\x05\x06\x07\x08\x09\x0a\x0b\x02' > "$WORK/corpus/versions"
printf '\x05\xaa\x55\x06\x01\x04\x64\x00\x00\x00\x67\xaa\x55\x06\x01\x04\x39\x00\x01\x00\x3b' > "$WORK/corpus/commands"

LOG="$WORK/fuzz.log"
set +e
"$WORK/packet_parser_fuzzer" -runs="$RUNS" -seed="${FUZZ_SEED:-1}" -max_len=2048 -print_final_stats=1 \
  -artifact_prefix="$WORK/" "$WORK/corpus" > "$LOG" 2>&1
RC=$?
set -e
EXECS=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$LOG" | grep -Eo '[0-9]+$' | tail -n1)
EXECS="${EXECS:-0}"
echo "fuzz executions: $EXECS (asked for $RUNS), exit code $RC, log $LOG"
if [ "$RC" -ne 0 ] || [ "$EXECS" -lt "$RUNS" ]; then
  tail -n 30 "$LOG" >&2
  write_junit "packet_parser_${RUNS}_runs" 1 "fuzzer exit $RC after $EXECS executions"
  exit 1
fi
write_junit "packet_parser_${RUNS}_runs" 0 ""
