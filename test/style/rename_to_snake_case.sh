#!/usr/bin/env bash
# One-off: renames octomap_sink's CamelCase sources and headers to the project's rule (snake_case for sources and
# headers; gtest files stay <Thing>Test.cpp in every package) and rewrites every reference. Idempotent.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/../.."
snake() { echo "$1" | sed -E 's/([a-z0-9])([A-Z])/\1_\2/g; s/([A-Z])([A-Z][a-z])/\1_\2/g' | tr 'A-Z' 'a-z'; }
mapfile -t files < <(git ls-files 'octomap_sink/*.h' 'octomap_sink/*.cpp' | grep -E '/[A-Z][A-Za-z]+\.(h|cpp)$' | grep -vE 'Test\.cpp$')
for f in "${files[@]}"; do
  dir=$(dirname "$f"); base=$(basename "$f"); new="$dir/$(snake "$base")"
  git mv "$f" "$new"
  old_name=${base%.*}; new_name=$(snake "$old_name"); ext=${base##*.}
  # Every mention of the file name (includes, CMake source lists, fuzz recipes, docs).
  { git grep -lz -E "\b${old_name}\.${ext}\b" -- . || true; } | xargs -0 -r sed -i -E "s/\b${old_name}\.${ext}\b/${new_name}.${ext}/g"
  echo "$f -> $new"
done
