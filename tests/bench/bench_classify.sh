#!/usr/bin/env bash
# Classification time per sequence in the stream (IncrementalPca::classify with the defaults)
# against 100 stored exemplars per class, 8 and 20 classes, with its peers in the same run.
set -euo pipefail
BUILD=${1:-build}
mkdir -p out/bench
{
  "$BUILD/bin/bench_classify" 8 100 16 400
  echo
  "$BUILD/bin/bench_classify" 20 100 16 200
} | tee out/bench/classify.md
