#!/usr/bin/env bash
# Capture benchmark (docs/benchmarks.md, "Capture benchmark"): markertrack on MSR Action3D motion
# drawn as marker videos unlike humanoidsrc, per condition and with every condition at once, on
# the held-out takes (MSR test subjects); the development takes (training subjects) are where
# parameters are chosen (`bench_capture --split dev`). Needs the MSR Action3D 2D skeletons
# beside the checkout (../shared/data/msr-action3d-2d); skipped with a message when absent.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
echo "bench_capture: machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)" \
  | tee "$OUT/capture.txt"
status=0
taskset -c 0 "$BUILD/bin/bench_capture" --split held-out --per-subject "${CAPTURE_PER_SUBJECT:-2}" \
  --json "$OUT/capture.json" 2>"$OUT/capture-takes.txt" | tee -a "$OUT/capture.txt" || status=$?
if [ "$status" -ne 0 ]; then
  tail -3 "$OUT/capture-takes.txt" >&2
  echo "bench_capture: failed (status $status); see $OUT/capture-takes.txt" | tee -a "$OUT/capture.txt"
fi
