#!/usr/bin/env bash
# markertrack benchmark (docs/benchmarks.md, "markertrack"): detector frames per second on one
# core at 640x480 and 1920x1080 on frames held in memory, against the straightforward OpenCV
# approach, and the cost of markertrack in a pipeline.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
echo "bench_track: machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
# One core: the detector and OpenCV (single-threaded) both on CPU 0.
taskset -c 0 "$BUILD/bin/bench_track" --json "$OUT/track.json" | tee "$OUT/track.txt"
# The same in a real pipeline with the humanoid source, when the plugin has it.
if gst-inspect-1.0 humanoidsrc >/dev/null 2>&1; then
  for size in "640 480" "1920 1080"; do
    set -- $size
    caps="video/x-raw,width=$1,height=$2"
    for with in "markertrack !" ""; do
      start=$(date +%s.%N)
      taskset -c 0 gst-launch-1.0 -q humanoidsrc num-buffers=600 ! "$caps" ! $with fakesink sync=false
      end=$(date +%s.%N)
      echo "bench_track: humanoidsrc ${1}x${2} ! ${with:-} fakesink: 600 frames in $(awk "BEGIN{print $end - $start}") s" \
        | tee -a "$OUT/track.txt"
    done
  done
else
  echo "bench_track: humanoidsrc not in the plugin; pipeline cost measured with appsrc above" | tee -a "$OUT/track.txt"
fi
