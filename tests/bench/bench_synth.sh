#!/usr/bin/env bash
# Relative-trace ranking (c = 20, p = 4 and p = 10) against the brute-force matrix computation.
# Results: out/bench/synth.json; summarised in docs/benchmarks.md ("Relative-trace ranking").
set -euo pipefail
BUILD=${1:-build}
mkdir -p out/bench
"$BUILD/bin/bench_synth" out/bench/synth.json
