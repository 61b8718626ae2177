#!/usr/bin/env bash
# make bench: runs every benchmark and prints where the results went.
set -euo pipefail
BUILD=${1:-build}
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
mkdir -p out/bench
echo "bench: machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
for b in tests/bench/bench_*.sh; do
  [ -e "$b" ] || continue
  echo "bench: $b"
  bash "$b" "$BUILD"
done
echo "bench: results in out/bench/ (summarised in docs/benchmarks.md)"
