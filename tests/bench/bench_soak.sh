#!/usr/bin/env bash
# Soak: SOAK_FRAMES (default 10^6) frames through the whole chain, small frames:
#   humanoidsrc (160x120) ! markertrack ! seqbuffer ! ipca (self-training on a model trained first,
#   saving every 200 sequences) ! lda-synth (learning ipca's decisions, answering each sequence)
#   ! skeletonrender (64x48) ! fakesink
# with the resident memory (VmRSS) of the process sampled every second. The claim (#17): after a
# warm-up (the first 10% of the run) RSS stays within 5 MB. Results: out/bench/soak.json (every
# sample) and out/bench/soak.txt.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
N=${SOAK_FRAMES:-1000000}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
src="humanoidsrc seed=3 repetitions=0 num-buffers=$N behaviours=random ! video/x-raw,width=160,height=120"
# A model to self-train from: two labelled rounds of M1..M6.
gst-launch-1.0 -q humanoidsrc seed=1 repetitions=2 ! video/x-raw,width=160,height=120 \
  ! markertrack ! seqbuffer mode=labels meta=tracked \
  ! ipca mode=train model-location="$tmp/m.mimic" ! lda-synth model-location="$tmp/s.lda" \
  ! fakesink
start=$(date +%s.%N)
gst-launch-1.0 -q $src ! markertrack ! seqbuffer mode=motion meta=tracked \
  ! ipca mode=self-train model-location="$tmp/m.mimic" save-interval=200 \
  ! lda-synth learn-from=classification model-location="$tmp/s.lda" trigger=imitate \
  ! skeletonrender width=64 height=48 ! fakesink &
pid=$!
: >"$tmp/rss"
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/^VmRSS/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  [ -n "$rss" ] && awk -v a="$(date +%s.%N)" -v b="$start" -v r="$rss" \
    'BEGIN { printf "%.1f %d\n", a - b, r }' >>"$tmp/rss"
  sleep 1
done
wait "$pid"
end=$(date +%s.%N)
python3 - "$tmp/rss" "$N" "$start" "$end" "$OUT" <<'PY'
import json, sys
path, n, start, end, out = sys.argv[1], int(sys.argv[2]), float(sys.argv[3]), float(sys.argv[4]), sys.argv[5]
samples = [tuple(map(float, l.split())) for l in open(path) if l.strip()]
wall = end - start
warm = [s for s in samples if s[0] >= 0.1 * wall]
kb = [s[1] for s in warm]
r = {"frames": n, "seconds": round(wall, 1), "frames_per_second": round(n / wall),
     "samples": len(samples), "warmup_seconds": round(0.1 * wall, 1),
     "rss_mb_after_warmup": {"first": round(kb[0] / 1024, 1), "min": round(min(kb) / 1024, 1),
                             "max": round(max(kb) / 1024, 1), "last": round(kb[-1] / 1024, 1)},
     "spread_mb": round((max(kb) - min(kb)) / 1024, 2),
     "flat_within_5_mb": (max(kb) - min(kb)) / 1024 <= 5.0,
     "rss_kb": [[round(t, 1), int(v)] for t, v in samples]}
json.dump(r, open(out + "/soak.json", "w"), indent=1)
line = ("soak: %d frames in %.0f s (%d frames/s); RSS after %.0f s of warm-up: first %.1f MB, "
        "min %.1f, max %.1f, last %.1f: spread %.2f MB (%s 5 MB)") % (
    n, wall, n / wall, 0.1 * wall, kb[0] / 1024, min(kb) / 1024, max(kb) / 1024, kb[-1] / 1024,
    r["spread_mb"], "within" if r["flat_within_5_mb"] else "NOT within")
print(line)
open(out + "/soak.txt", "w").write(line + "\n")
PY
