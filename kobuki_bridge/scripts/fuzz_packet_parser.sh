#!/usr/bin/env bash
# The packet-parser fuzz campaign alone (kept for habit): test/fuzz/run_fuzzers.sh builds and runs it with
# every other target of the repository; see there for the options, e.g. --runs N, --ci.
#
#   fuzz_packet_parser.sh [--ci | --campaign] [run_fuzzers.sh options]
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
MODE=--campaign
case "${1:-}" in --ci|--campaign) MODE="$1"; shift ;; esac
exec "$ROOT/test/fuzz/run_fuzzers.sh" "$MODE" --only packet_parser "$@"
