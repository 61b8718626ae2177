#!/usr/bin/env bash
# Soak (#17): SOAK_FRAMES (default 10^6) frames of real motion through the learning chain
#   filesrc ! markerparse ! seqbuffer mode=labels
#     ! ipca mode=self-train save-interval=200 (on a model trained first, saving every 200 learned)
#     ! lda-synth learn-from=classification trigger=imitate (learning ipca's decisions and answering
#       each sequence with a synthesised one) ! fakesink
# with the resident memory (VmRSS) of gst-launch-1.0 sampled every second. The claim: after a
# warm-up RSS stays within 5 MB; exit status 1 when it does not. The warm-up ends when the state
# that bounds memory has reached its bounds: every class's exemplar store (store-per-class) full
# in the model on disk (`mimic model show`, polled every second until then; saved every 200
# sequences, so up to ~200 sequences late), and not before the first 10 % of the run. It must end
# within the first half of the run, or the soak fails too.
#
# The motion: MSR Action3D's 2D skeletons (Li, Zhang & Liu, CVPR workshops 2010; 567 sequences,
# 20 joints, 15 fps; `mimic import msr-action3d`), every sequence of every subject in the order
# subject, repetition, action (so that neighbours have different actions and seqbuffer cuts
# each at its label), replayed end to end with the time running on until SOAK_FRAMES rows. The
# starting model: one labelled pass over the training subjects 1 3 5 7 9 (mode=train). Skipped
# with a message when the data set is absent (MIMIC_SHARED_DIR, default ../shared).
# Results: out/bench/soak.json (every sample) and out/bench/soak.txt.
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
mkdir -p "$OUT"
DATA=${MIMIC_SHARED_DIR:-../shared}/data/msr-action3d-2d
if [ ! -d "$DATA" ]; then
  echo "bench_soak: $DATA not found (MSR Action3D 2D skeletons), skipped"
  exit 0
fi
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
N=${SOAK_FRAMES:-1000000}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$BUILD/bin/mimic" import msr-action3d "$DATA" -o "$tmp/msr" -q >/dev/null

# One marker CSV of the sequences of SUBJECTS (all when empty), repeated until FRAMES rows (one
# pass when 0), frame j at j/15 s.
concat() {
  python3 - "$tmp/msr" "$1" "$2" "$3" <<'PY'
import glob, os, re, sys
folder, out, frames, subjects = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4].split()
seqs = []
for f in glob.glob(os.path.join(folder, "a*_s*_e*.csv")):
    a, s, e = map(int, re.match(r"a(\d+)_s(\d+)_e(\d+)\.csv", os.path.basename(f)).groups())
    if not subjects or str(s) in subjects:
        seqs.append(((s, e, a), f))
seqs.sort()
header, rows = None, []
for _, f in seqs:
    lines = open(f).read().splitlines()
    head = [l for l in lines if l.startswith("#") and l.split(":")[0] in
            ("# mimic markers v1", "# dims", "# markers", "# bones", "# fps")]
    cols = next(l for l in lines if l.startswith("time,"))
    header = header or head + [cols]
    rows.append([l.split(",", 1)[1] for l in lines if l and not l.startswith("#") and l != cols])
with open(out, "w") as o:
    o.write("\n".join(header) + "\n")
    j, total = 0, frames or sum(map(len, rows))
    while j < total:
        for r in rows:
            for line in r:
                if j == total:
                    break
                o.write("%.6f,%s\n" % (j / 15.0, line))
                j += 1
PY
}
concat "$tmp/train.csv" 0 "1 3 5 7 9"
concat "$tmp/soak.csv" "$N" ""
gst-launch-1.0 -q filesrc location="$tmp/train.csv" ! markerparse ! seqbuffer mode=labels \
  ! ipca mode=train model-location="$tmp/m.mimic" \
  ! lda-synth learn-from=labels model-location="$tmp/s.lda" ! fakesink
start=$(date +%s.%N)
gst-launch-1.0 -q filesrc location="$tmp/soak.csv" ! markerparse ! seqbuffer mode=labels \
  ! ipca mode=self-train model-location="$tmp/m.mimic" save-interval=200 \
  ! lda-synth learn-from=classification model-location="$tmp/s.lda" trigger=imitate \
  ! fakesink &
pid=$!
: >"$tmp/rss"
: >"$tmp/stores"
full=
while kill -0 "$pid" 2>/dev/null; do
  rss=$(awk '/^VmRSS/ {print $2}' "/proc/$pid/status" 2>/dev/null || true)
  now=$(date +%s.%N)
  [ -n "$rss" ] && awk -v a="$now" -v b="$start" -v r="$rss" \
    'BEGIN { printf "%.1f %d\n", a - b, r }' >>"$tmp/rss"
  # Until every class's exemplar store is at its cap (store-per-class) in the model on disk
  # (saved every 200 learned sequences): the time, the smallest store, the cap, k, sequences.
  if [ -z "$full" ] &&
    "$BUILD/bin/mimic" model show "$tmp/m.mimic" --json "$tmp/show.json" >/dev/null 2>&1; then
    rc=0
    python3 - "$tmp/show.json" "$now" "$start" >>"$tmp/stores" <<'PY' || rc=$?
import json, sys
m = json.load(open(sys.argv[1]))
low = min(c["stored"] for c in m["classes"])
print("%.1f %d %d %d %d" % (float(sys.argv[2]) - float(sys.argv[3]), low, m["store_per_class"],
                            m["k"], m["updates"]))
sys.exit(3 if low >= m["store_per_class"] else 0)
PY
    [ "$rc" = 3 ] && full=yes
  fi
  sleep 1
done
wait "$pid"
end=$(date +%s.%N)
"$BUILD/bin/mimic" model show "$tmp/m.mimic" >"$tmp/model.txt" 2>&1 || true
python3 - "$tmp/rss" "$tmp/stores" "$N" "$start" "$end" "$OUT" "$tmp/model.txt" "$(nproc)" \
  "$(cut -d' ' -f1-3 /proc/loadavg)" <<'PY'
import json, sys
path, stores, n, start, end, out, model, cores, load = sys.argv[1:10]
n, start, end = int(n), float(start), float(end)
samples = [tuple(map(float, l.split())) for l in open(path) if l.strip()]
polls = [tuple(map(float, l.split())) for l in open(stores) if l.strip()]
wall = end - start
# The warm-up ends when every exemplar store is at its cap in the saved model (the state that
# bounds the classifier's memory), and not before the first 10 % of the run.
full = next((p for p in polls if p[1] >= p[2]), None)
warmup = max(0.1 * wall, full[0] if full else wall)
warm = [s for s in samples if s[0] >= warmup]
kb = [s[1] for s in warm] or [float("nan")]
spread = (max(kb) - min(kb)) / 1024
# A claim needs most of the run: the warm-up must end within its first half.
ok = full is not None and warmup <= 0.5 * wall and spread <= 5.0
r = {"frames": n, "seconds": round(wall, 1), "frames_per_second": round(n / wall),
     "machine": "%s cores, load average at the end %s" % (cores, load),
     "samples": len(samples), "warmup_seconds": round(warmup, 1),
     "stores_full": None if full is None else
         {"seconds": full[0], "store_per_class": int(full[2]), "k": int(full[3]),
          "sequences_learned": int(full[4])},
     "store_polls": [list(p) for p in polls],
     "rss_mb_peak_during_warmup": round(max(s[1] for s in samples if s[0] < warmup) / 1024, 1),
     "rss_mb_after_warmup": {"first": round(kb[0] / 1024, 1), "min": round(min(kb) / 1024, 1),
                             "max": round(max(kb) / 1024, 1), "last": round(kb[-1] / 1024, 1)},
     "spread_mb": round(spread, 2), "flat_within_5_mb": ok,
     "model_after": open(model).read().splitlines()[:12],
     "rss_kb": [[round(t, 1), int(v)] for t, v in samples]}
json.dump(r, open(out + "/soak.json", "w"), indent=1)
if full is None:
    why = "the exemplar stores were never all full (smallest %d of %d at the last poll)" % (
        polls[-1][1], polls[-1][2]) if polls else "the model was never read"
else:
    why = "every store full (%d per class, k %d) after %.0f s, %d sequences" % (
        full[2], full[3], full[0], full[4])
line = ("soak: %d frames in %.0f s (%d frames/s; %s); %s; RSS after the %.0f s warm-up: first "
        "%.1f MB, min %.1f, max %.1f, last %.1f: spread %.2f MB (%s)") % (
    n, wall, n / wall, r["machine"], why, warmup, kb[0] / 1024, min(kb) / 1024, max(kb) / 1024,
    kb[-1] / 1024, spread, "within 5 MB" if ok else
    "NOT within 5 MB" if spread > 5.0 else "warm-up longer than half the run")
print(line)
open(out + "/soak.txt", "w").write(line + "\n")
sys.exit(0 if ok else 1)
PY
