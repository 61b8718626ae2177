#!/usr/bin/env bash
# The whole imitation chain at 640x480: humanoidsrc ! markertrack ! seqbuffer ! ipca ! lda-synth !
# fakesink, as a multiple of real time at 30 fps: (N / 30 s) / wall clock of gst-launch-1.0 over N
# frames. The source is not live, so the chain runs as fast as it can. The lda-synth runs in
# trigger=imitate (answers every classified sequence), ipca in train mode on labelled sequences.
# Also the CPU time (user + sys), which a loaded machine disturbs less than the wall clock.
# Results: out/bench/chain.txt.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
N=${CHAIN_FRAMES:-1800}
chain() {
  local what=$1
  shift
  /usr/bin/time -o "$tmp/time" -f "%e %U %S" gst-launch-1.0 -q "$@" >/dev/null
  read -r wall user sys <"$tmp/time"
  awk -v w="$what" -v t="$wall" -v u="$user" -v s="$sys" -v n="$N" 'BEGIN {
    c = u + s
    printf "%s: %d frames in %.2f s wall = %.2fx real time at 30 fps (%.2f ms/frame); CPU %.2f s = %.2fx real time per core used\n", w, n, t, (n / 30) / t, 1000 * t / n, c, (n / 30) / c }'
}
{
  echo "# $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
  for i in 1 2 3; do
    rm -f "$tmp"/*.mimicmodel
    chain "whole chain 640x480" humanoidsrc num-buffers="$N" seed=1 \
      ! video/x-raw,width=640,height=480 ! markertrack ! seqbuffer mode=labels meta=tracked \
      ! ipca mode=train model-location="$tmp/m.mimicmodel" \
      ! lda-synth trigger=imitate ! fakesink
    chain "source only 640x480" humanoidsrc num-buffers="$N" seed=1 \
      ! video/x-raw,width=640,height=480 ! fakesink
  done
} 2>&1 | tee "$OUT/chain.txt"
