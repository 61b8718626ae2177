#!/usr/bin/env bash
# MSR Action3D cross-subject accuracy (Li, Zhang & Liu, CVPR workshops 2010), both sample spaces,
# default settings, plus the class-mean, velocity and live-stream-limits variants. Results: out/bench/eval-msr*.json
# and out/bench/eval-msr.txt.
set -euo pipefail
BUILD=${1:-build}
DATA=../shared/data/msr-action3d-2d
OUT=out/bench
mkdir -p "$OUT"
if [ ! -d "$DATA" ]; then
  echo "bench_eval: $DATA not found, skipped"
  exit 0
fi
{
  echo "# mimic eval msr-action3d $DATA"
  TIMEFORMAT="%R s wall, %U s user"
  time "$BUILD/bin/mimic" eval msr-action3d "$DATA" --json "$OUT/eval-msr.json" 2>/dev/null
  echo "# --classify-by class-mean"
  "$BUILD/bin/mimic" eval msr-action3d "$DATA" --classify-by class-mean \
    --json "$OUT/eval-msr-class-mean.json" 2>/dev/null
  echo "# --velocity"
  "$BUILD/bin/mimic" eval msr-action3d "$DATA" --velocity --json "$OUT/eval-msr-velocity.json" \
    2>/dev/null
  echo "# --max-gap 0.2 --max-missing 0.2 (seqbuffer's live-stream limits)"
  "$BUILD/bin/mimic" eval msr-action3d "$DATA" --max-gap 0.2 --max-missing 0.2 \
    --json "$OUT/eval-msr-live-limits.json" 2>/dev/null
} 2>&1 | tee "$OUT/eval-msr.txt"
