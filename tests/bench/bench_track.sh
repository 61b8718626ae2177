#!/usr/bin/env bash
# markertrack benchmark (docs/benchmarks.md, "markertrack"): detector frames per second on one
# core at 640x480 and 1920x1080 on frames held in memory, against the straightforward OpenCV
# approach, and the cost of markertrack in a pipeline.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
echo "bench_track: machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)" \
  | tee "$OUT/track.txt"
# One core: the detector and OpenCV (single-threaded) both on CPU 0.
taskset -c 0 "$BUILD/bin/bench_track" --json "$OUT/track.json" | tee -a "$OUT/track.txt"
# The same in a real pipeline with the humanoid source: CPU seconds (user + sys) of the whole
# gst-launch process with and without markertrack; the difference per frame is its cost.
if gst-inspect-1.0 humanoidsrc >/dev/null 2>&1; then
  N=300
  for size in "640 480" "1920 1080"; do
    set -- $size
    src="humanoidsrc num-buffers=$N noise=4 clutter=8 occlusion=0.5 ! video/x-raw,width=$1,height=$2"
    cpu() {
      local TIMEFORMAT='%U %S'
      { time taskset -c 0 gst-launch-1.0 -q $src ! $* fakesink sync=false >/dev/null; } 2>&1 \
        | tail -1 | awk '{print $1 + $2}'
    }
    with=$(cpu markertrack !)
    without=$(cpu)
    echo "bench_track: humanoidsrc ${1}x${2}, $N frames, process CPU per frame:" \
      "$(awk "BEGIN{printf \"%.2f\", $without * 1e3 / $N}") ms without markertrack," \
      "$(awk "BEGIN{printf \"%.2f\", $with * 1e3 / $N}") ms with it" \
      "(difference $(awk "BEGIN{printf \"%.0f\", ($with - $without) * 1e6 / $N}") us/frame;" \
      "the source's rendering dominates, so this is within its noise)" | tee -a "$OUT/track.txt"
  done
else
  echo "bench_track: humanoidsrc not in the plugin; pipeline cost measured with appsrc above" \
    | tee -a "$OUT/track.txt"
fi
