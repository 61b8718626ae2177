#!/usr/bin/env bash
# `mimic validate` against the pipeline's length (#17: linear, 2,000 elements in under 1 s):
# fakesrc ! identity x (N-2) ! fakesink for N = 250 .. 4000, and the peer in the same run:
# gst-launch-1.0 building the same graph from its text and running it to EOS with no buffer
# (num-buffers=0). Also the ratio of each time to the time for half as many elements (2 = linear,
# 4 = quadratic). Results: out/bench/validate.txt.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
t() { /usr/bin/time -f "%e" -o "$tmp/t" "$@" >/dev/null 2>&1 || true; cat "$tmp/t"; }
{
  echo "# $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs)"
  printf '%6s %12s %8s %16s\n' elements "validate s" ratio "gst-launch s"
  prev=""
  for n in 250 500 1000 2000 4000; do
    {
      echo "pipeline:"
      echo "  - element: fakesrc"
      for ((i = 0; i < n - 2; i++)); do echo "  - element: identity"; done
      echo "  - element: fakesink"
    } >"$tmp/p$n.yaml"
    launch="fakesrc num-buffers=0"
    for ((i = 0; i < n - 2; i++)); do launch+=" ! identity"; done
    launch+=" ! fakesink"
    best=""
    for rep in 1 2 3; do
      s=$(t "$BUILD/bin/mimic" validate "$tmp/p$n.yaml")
      best=$(echo "$s $best" | awk '{m=$1; for(i=2;i<=NF;i++) if($i<m) m=$i; print m}')
    done
    g=$(t gst-launch-1.0 -q $launch)
    ratio=$([ -n "$prev" ] && awk -v a="$best" -v b="$prev" 'BEGIN{printf "%.2f", a/b}' || echo "-")
    printf '%6d %12s %8s %16s\n' "$n" "$best" "$ratio" "$g"
    prev=$best
  done
} 2>&1 | tee "$OUT/validate.txt"
