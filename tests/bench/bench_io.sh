#!/usr/bin/env bash
# Marker files: CSV write/read throughput, MSR Action3D parse, and the whole import + check as a
# user runs them. Results: out/bench/io.json and out/bench/io-import.txt.
set -euo pipefail
BUILD=${1:-build}
DATA=../shared/data/msr-action3d-2d
OUT=out/bench
mkdir -p "$OUT"
args=()
[ -d "$DATA" ] && args=("$DATA")
"$BUILD/bin/bench_io" "${args[@]}" | tee "$OUT/io.json"
if [ -d "$DATA" ]; then
  tmp=$(mktemp -d)
  {
    echo "# mimic import msr-action3d $DATA -o TMP; then mimic markers check TMP/*.csv"
    for i in 1 2 3; do
      rm -rf "$tmp/out"
      /usr/bin/time -f "import: %e s wall, %U s user, %S s sys" \
        "$BUILD/bin/mimic" import msr-action3d "$DATA" -o "$tmp/out" >/dev/null
      /usr/bin/time -f "check:  %e s wall, %U s user, %S s sys" \
        "$BUILD/bin/mimic" markers check "$tmp"/out/*.csv >/dev/null
    done
  } 2>&1 | tee "$OUT/io-import.txt"
  rm -rf "$tmp"
fi
