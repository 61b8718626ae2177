#!/usr/bin/env bash
# The built-in performer and the marker stream elements: drawing cost per frame (bench_stream),
# then whole pipelines as a user runs them (CPU and wall time of gst-launch-1.0).
# Results: out/bench/stream.json and out/bench/stream-pipelines.txt.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
"$BUILD/bin/bench_stream" | tee "$OUT/stream.json"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
run() {
  local what=$1
  shift
  /usr/bin/time -f "$what: %e s wall, %U s user, %S s sys" gst-launch-1.0 -q "$@" >/dev/null
}
{
  echo "# 600 frames (20 s at 30 fps) each"
  for i in 1 2 3; do
    run "humanoidsrc 640x480 BGR ! fakesink" humanoidsrc num-buffers=600 \
      ! video/x-raw,format=BGR,width=640,height=480 ! fakesink
    run "humanoidsrc 640x480 I420 ! fakesink" humanoidsrc num-buffers=600 \
      ! video/x-raw,format=I420,width=640,height=480 ! fakesink
    run "humanoidsrc ! markerenc meta=truth ! filesink" humanoidsrc num-buffers=600 \
      ! video/x-raw,width=640,height=480 ! markerenc meta=truth ! filesink location="$tmp/t.csv"
    run "filesrc ! markerparse ! fakesink" filesrc location="$tmp/t.csv" ! markerparse ! fakesink
    run "filesrc ! markerparse ! skeletonrender 640x480 I420 ! fakesink" filesrc \
      location="$tmp/t.csv" ! markerparse ! skeletonrender ! video/x-raw,format=I420 ! fakesink
  done
} 2>&1 | tee "$OUT/stream-pipelines.txt"
