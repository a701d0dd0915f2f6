#!/usr/bin/env bash
# Builds and runs every libFuzzer target of the repository: each <pkg>/test/fuzz/<name>_fuzzer.build
# (a bash recipe setting SOURCES=(...) repo-relative .cpp files besides <name>_fuzzer.cpp,
# CXXFLAGS_EXTRA=(...), LIBS=(...); it may use $ROOT and $WS) with its seed corpus
# <pkg>/test/fuzz/corpus/<name>/, compiled by clang++ with ASan + UBSan + libFuzzer.
#
#   test/fuzz/run_fuzzers.sh --campaign [--only NAME]... [--runs N] [--seconds S] [--junit FILE]
#   test/fuzz/run_fuzzers.sh --ci       [--only NAME]... [--junit FILE]
#
# --campaign: each target for 10^6 executions or 10 minutes, whichever comes first (--runs / --seconds
#             change that), growing a corpus kept in the work directory between campaigns.
# --ci:       a short pass: the committed seed corpus is replayed, then 5000 more executions (at most
#             60 s) per target; registered as a test of kinect_vo_bringup.
# For each target it prints executions, time and findings (crash, timeout, leak or out-of-memory
# inputs, kept under WORK/<name>/findings/), and exits non-zero on any finding or a target that does not
# build; 2 when clang++ is missing. A finding is replayed with: WORK/<name>/<name> FILE.
# Environment: FUZZ_WORK_DIR (default ${TMPDIR:-/tmp}/kinect_vo_fuzz_<hash of the checkout path>; never
# inside the repository),
# CXX (default clang++), KINECT_VO_WS (the catkin workspace, default .ws beside the sources: generated
# message headers in devel/include), FUZZ_SEED (default 1), FUZZ_JOBS (parallel builds, default 2).
set -uo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd -P)"  # physical: one work directory however it is reached
WS="${KINECT_VO_WS:-$ROOT/.ws}"
# One work directory per checkout, so two checkouts on one machine do not share builds or corpora.
WORK="${FUZZ_WORK_DIR:-${TMPDIR:-/tmp}/kinect_vo_fuzz_$(printf '%s' "$ROOT" | md5sum | cut -c1-8)}"
CXX="${CXX:-clang++}"
MODE=""
RUNS=""
SECONDS_LIMIT=""
JUNIT=""
ONLY=()
while [ $# -gt 0 ]; do
  case "$1" in
    --campaign|--ci) MODE="${1#--}"; shift ;;
    --only) ONLY+=("$2"); shift 2 ;;
    --runs) RUNS="$2"; shift 2 ;;
    --seconds) SECONDS_LIMIT="$2"; shift 2 ;;
    --junit) JUNIT="$2"; shift 2 ;;
    -h|--help) sed -n '2,22p' "${BASH_SOURCE[0]}"; exit 0 ;;
    *) echo "run_fuzzers.sh: unknown argument $1 (see --help)" >&2; exit 2 ;;
  esac
done
if [ -z "$MODE" ]; then echo "run_fuzzers.sh: give --campaign or --ci (see --help)" >&2; exit 2; fi
if [ "$MODE" = campaign ]; then RUNS="${RUNS:-1000000}"; SECONDS_LIMIT="${SECONDS_LIMIT:-600}"
else RUNS="${RUNS:-5000}"; SECONDS_LIMIT="${SECONDS_LIMIT:-60}"; fi
case "$(cd "$(dirname "$WORK")" 2>/dev/null && pwd)/" in
  "$ROOT"/*) echo "run_fuzzers.sh: FUZZ_WORK_DIR must be outside the repository" >&2; exit 2 ;;
esac

JUNIT_CASES=()
write_junit() {
  [ -n "$JUNIT" ] || return 0
  mkdir -p "$(dirname "$JUNIT")"
  local failures=0 c
  for c in "${JUNIT_CASES[@]}"; do case "$c" in *"<failure"*) failures=$((failures + 1)) ;; esac; done
  {
    echo '<?xml version="1.0" encoding="UTF-8"?>'
    echo "<testsuite name=\"fuzz_$MODE\" tests=\"${#JUNIT_CASES[@]}\" failures=\"$failures\" errors=\"0\">"
    for c in "${JUNIT_CASES[@]}"; do echo "$c"; done
    echo "</testsuite>"
  } > "$JUNIT"
}
junit_case() {  # name message(empty: passed)
  local xml="  <testcase classname=\"fuzz.$MODE\" name=\"$1\">"
  [ -z "$2" ] || xml+="<failure message=\"$(printf '%s' "$2" | sed 's/&/\&amp;/g; s/"/\&quot;/g; s/</\&lt;/g')\"/>"
  JUNIT_CASES+=("$xml</testcase>")
}

if ! command -v "$CXX" > /dev/null; then
  echo "run_fuzzers.sh: $CXX not found (Debian: clang libclang-rt-14-dev)" >&2
  junit_case build "$CXX not found"
  write_junit
  exit 2
fi

mapfile -t RECIPES < <(cd "$ROOT" && ls -1 */test/fuzz/*_fuzzer.build 2>/dev/null | sort)
TARGETS=()
for recipe in "${RECIPES[@]}"; do
  name="$(basename "$recipe" .build)"
  if [ ${#ONLY[@]} -gt 0 ]; then
    keep=0
    for o in "${ONLY[@]}"; do [ "$o" = "$name" ] || [ "$o" = "${name%_fuzzer}" ] && keep=1; done
    [ "$keep" = 1 ] || continue
  fi
  TARGETS+=("$recipe")
done
if [ ${#TARGETS[@]} -eq 0 ]; then echo "run_fuzzers.sh: no fuzz target found" >&2; exit 1; fi
mkdir -p "$WORK"
echo "fuzz $MODE: ${#TARGETS[@]} targets, up to $RUNS executions or $SECONDS_LIMIT s each; work directory $WORK"

# Builds one target into $WORK/<name>/<name>; the log is $WORK/<name>/build.log.
build_target() {
  local recipe="$1" name dir
  name="$(basename "$recipe" .build)"
  dir="$WORK/$name"
  mkdir -p "$dir"
  (
    SOURCES=(); CXXFLAGS_EXTRA=(); LIBS=()
    # shellcheck disable=SC1090
    source "$ROOT/$recipe"
    local sources=() s
    for s in "${SOURCES[@]}"; do sources+=("$ROOT/$s"); done
    "$CXX" -std=c++17 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined -g -O1 \
      -fno-omit-frame-pointer "${CXXFLAGS_EXTRA[@]}" "$ROOT/${recipe%.build}.cpp" "${sources[@]}" \
      "${LIBS[@]}" -o "$dir/$name.new" && mv "$dir/$name.new" "$dir/$name"
  ) > "$dir/build.log" 2>&1
}

# Builds in parallel (the compiles are the slow part of a CI pass).
JOBS="${FUZZ_JOBS:-2}"
declare -A BUILD_RC
pids=()
names=()
for recipe in "${TARGETS[@]}"; do
  while [ "$(jobs -rp | wc -l)" -ge "$JOBS" ]; do sleep 0.2; done
  build_target "$recipe" &
  pids+=($!)
  names+=("$(basename "$recipe" .build)")
done
for i in "${!pids[@]}"; do
  wait "${pids[$i]}"
  BUILD_RC[${names[$i]}]=$?
done

FAILED=0
printf '%-28s %10s %9s %9s  %s\n' target executions "time[s]" findings result
for recipe in "${TARGETS[@]}"; do
  name="$(basename "$recipe" .build)"
  dir="$WORK/$name"
  seeds="$ROOT/$(dirname "$recipe")/corpus/${name%_fuzzer}"
  if [ "${BUILD_RC[$name]}" -ne 0 ]; then
    printf '%-28s %10s %9s %9s  %s\n' "$name" - - - "BUILD FAILED ($dir/build.log)"
    tail -n 20 "$dir/build.log" >&2
    junit_case "$name" "does not build: $(grep -m1 'error' "$dir/build.log")"
    FAILED=1
    continue
  fi
  # New inputs go to a corpus in the work directory; the committed seeds are only read. The CI pass starts
  # from the seeds alone, so an earlier campaign on the same machine cannot change what it runs.
  corpus="$dir/corpus"
  [ "$MODE" = ci ] && corpus="$dir/corpus_ci" && rm -rf "$corpus"
  findings="$dir/findings"
  mkdir -p "$corpus" "$findings"
  MAX_LEN=""
  MAX_LEN="$(SOURCES=(); CXXFLAGS_EXTRA=(); LIBS=(); source "$ROOT/$recipe" > /dev/null 2>&1; echo "${MAX_LEN:-}")"
  extra=()
  [ -n "$MAX_LEN" ] && extra+=("-max_len=$MAX_LEN")
  [ -d "$seeds" ] || { echo "run_fuzzers.sh: $name has no seed corpus ($seeds)" >&2; seeds=""; }
  touch "$dir/.started"
  start=$(date +%s.%N)
  "$dir/$name" -runs="$RUNS" -max_total_time="$SECONDS_LIMIT" -seed="${FUZZ_SEED:-1}" -timeout=10 \
    -rss_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/" "${extra[@]}" \
    "$corpus" ${seeds:+"$seeds"} > "$dir/fuzz.log" 2>&1
  rc=$?
  end=$(date +%s.%N)
  execs=$(grep -Eo 'stat::number_of_executed_units: *[0-9]+' "$dir/fuzz.log" | grep -Eo '[0-9]+$' | tail -n1)
  execs="${execs:-0}"
  # Inputs written during this run (a finding already kept from an earlier run is written again).
  new=$(find "$findings" -type f -newer "$dir/.started" | wc -l)
  elapsed=$(awk -v a="$start" -v b="$end" 'BEGIN { printf "%.1f", b - a }')
  result=ok
  if [ "$rc" -ne 0 ] || [ "$new" -gt 0 ]; then
    result="FINDING (exit $rc; $findings; log $dir/fuzz.log)"
    [ "$new" -gt 0 ] || { result="FAILED (exit $rc, no input kept; log $dir/fuzz.log)"; new=0; }
    grep -m3 -E 'ERROR: |runtime error|SUMMARY' "$dir/fuzz.log" >&2
    junit_case "$name" "$execs executions: exit $rc, $new findings in $findings"
    FAILED=1
  else
    junit_case "$name" ""
  fi
  printf '%-28s %10s %9s %9s  %s\n' "$name" "$execs" "$elapsed" "$new" "$result"
done
write_junit
exit "$FAILED"
