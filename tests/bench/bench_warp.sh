#!/usr/bin/env bash
# Warped-neighbour classification per sequence against 100 stored exemplars per class (20 classes;
# synthetic and MSR Action3D stores), the pruned search against the brute force in the same run
# (Google Benchmark; tests/bench/bench_warp.cpp). Results: out/bench/warp.txt, out/bench/warp.json
# (the defaults: k 16, displacement, shortlist; with their peers in the same run: the same setting
# with the exact search, classify-exact, and the defaults until session 11, classify-k8) and
# out/bench/warp-k8.{txt,json} (k 8 without displacement: its pruned search against its brute
# force; docs/evaluation.md, "Session 11").
set -euo pipefail
BUILD=${1:-build}
mkdir -p out/bench
# Five repetitions, their median reported: the machine is shared and one run varies by 15%.
"$BUILD/bin/bench_warp" --benchmark_repetitions=5 --benchmark_report_aggregates_only=true \
  --benchmark_min_time=0.3 --benchmark_out=out/bench/warp.json --benchmark_out_format=json \
  | tee out/bench/warp.txt
"$BUILD/bin/bench_warp" --k 8 --warp-displacement 0 --warp-shortlist-rows 0 \
  --benchmark_repetitions=5 --benchmark_report_aggregates_only=true --benchmark_min_time=0.3 \
  --benchmark_out=out/bench/warp-k8.json --benchmark_out_format=json \
  | tee out/bench/warp-k8.txt
