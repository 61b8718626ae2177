#!/usr/bin/env bash
# Warped-neighbour classification per sequence against 100 stored exemplars per class (20 classes;
# synthetic and MSR Action3D stores), the pruned search against the brute force in the same run
# (Google Benchmark; tests/bench/bench_warp.cpp). Results: out/bench/warp.txt, out/bench/warp.json.
set -euo pipefail
BUILD=${1:-build}
mkdir -p out/bench
"$BUILD/bin/bench_warp" --benchmark_out=out/bench/warp.json --benchmark_out_format=json \
  | tee out/bench/warp.txt
