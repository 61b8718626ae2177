#!/usr/bin/env bash
# MSR Action3D (Li, Zhang & Liu, CVPR workshops 2010), 2D joints: the leave-one-subject-out run on
# the training subjects the defaults were chosen by, and the cross-subject protocol with the
# defaults (timed: the whole run, reading the 567 files included). Results: out/bench/eval-msr*.json
# and out/bench/eval-msr.txt.
set -euo pipefail
BUILD=${1:-build}
DATA=${MIMIC_SHARED_DIR:-../shared}/data/msr-action3d-2d
OUT=out/bench
mkdir -p "$OUT"
if [ ! -d "$DATA" ]; then
  echo "bench_eval: $DATA not found, skipped"
  exit 0
fi
{
  TIMEFORMAT="%R s wall, %U s user"
  echo "# mimic eval msr-action3d $DATA --loso (training subjects only)"
  time "$BUILD/bin/mimic" eval msr-action3d "$DATA" --loso --json "$OUT/eval-msr-loso.json" 2>/dev/null
  echo "# mimic eval msr-action3d $DATA (cross-subject), three runs"
  for i in 1 2 3; do
    time "$BUILD/bin/mimic" eval msr-action3d "$DATA" --json "$OUT/eval-msr.json" 2>/dev/null >/dev/null
  done
  "$BUILD/bin/mimic" eval msr-action3d "$DATA" 2>/dev/null
  echo "# the paper's scenario: subject 1 labelled, 3 5 7 9 self-trained, then the test subjects"
  "$BUILD/bin/mimic" eval msr-action3d "$DATA" --self-train --json "$OUT/eval-msr-self-train.json" \
    2>/dev/null
} 2>&1 | tee "$OUT/eval-msr.txt"
