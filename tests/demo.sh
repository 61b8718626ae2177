#!/usr/bin/env bash
# make demo: runs pipelines/demo.yaml (no camera, no robot) and prints a short summary.
# Usage: tests/demo.sh [BUILD_DIR]   (outputs in out/)
set -euo pipefail
BUILD=${1:-build}
MIMIC="$BUILD/bin/mimic"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
OUT=out
mkdir -p "$OUT"
rm -f "$OUT/demo.mp4" "$OUT/synth.csv" "$OUT/servo-log.csv" "$OUT/model.lda" "$OUT/model.mimic"
echo "demo: mimic $("$MIMIC" --version)"

t0=$(date +%s.%N)
"$MIMIC" run pipelines/demo.yaml --set "out=$OUT" --json "$OUT/demo-run.json" \
  >"$OUT/demo-messages.txt"
t1=$(date +%s.%N)
echo "demo: trained ipca and lda-synth on humanoidsrc's M1..M6, synthesised (${OUT}/demo.mp4)"

# Then a stream of new, unlabelled performances in random order, classified while learning.
"$MIMIC" run pipelines/classify.yaml --set "model=$OUT/model.mimic" -q \
  --json "$OUT/classify-run.json" >/dev/null
t2=$(date +%s.%N)
echo "demo: classified a stream of new performances with self-training (${OUT}/classify-run.json)"
"$MIMIC" model show "$OUT/model.mimic" --json "$OUT/model.json" >/dev/null

# Frames of the video as decoded by GStreamer (not what the muxer was given).
decode="$OUT/.decode.yaml"
printf 'params: {in: {path: true}}\nlaunch: filesrc location=${in} ! qtdemux ! avdec_h264 ! fakesink name=frames\n' >"$decode"
"$MIMIC" run "$decode" --set "in=$OUT/demo.mp4" -q --json "$OUT/.decode.json" >/dev/null
rm -f "$decode"
video_frames=$(/usr/bin/python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["sinks"]["frames"])' "$OUT/.decode.json")
rm -f "$OUT/.decode.json"

# Plots from the demo's own CSVs (gnuplot).
plots=""
if command -v gnuplot >/dev/null; then
  mkdir -p "$OUT/plots"
  gnuplot <<GP
set terminal png size 900,500 noenhanced
set datafile separator ","
set key outside
set output "$OUT/plots/synth-markers.png"
set title "Synthesised behaviours (M2+M5, then the 4 chosen): marker heights"
set xlabel "time (s)"; set ylabel "image y (px, down)"
set yrange [*:*] reverse
plot "$OUT/synth.csv" every ::1 using 1:13 with lines title "r_hand.y", \
     "" every ::1 using 1:19 with lines title "l_hand.y", \
     "" every ::1 using 1:28 with lines title "r_foot.y", \
     "" every ::1 using 1:34 with lines title "l_foot.y"
set output "$OUT/plots/servo-targets.png"
set title "KHR-1 servo targets (log backend)"
set ylabel "target (degrees)"; set yrange [*:*] noreverse
plot for [c in "1 2 4 5 13 18"] "$OUT/servo-log.csv" every ::1 using 1:(\$2==c ? \$3 : 1/0) with lines title "channel ".c
GP
  plots="$OUT/plots/synth-markers.png $OUT/plots/servo-targets.png"
fi

/usr/bin/python3 - "$OUT" "$t0" "$t1" "$video_frames" "$plots" "$t2" <<'PY'
import json, os, re, sys
out, t0, t1, video_frames, plots = sys.argv[1], float(sys.argv[2]), float(sys.argv[3]), int(sys.argv[4]), sys.argv[5]
t2 = float(sys.argv[6])
cls = json.load(open(os.path.join(out, "classify-run.json")))
results = [m for m in cls.get("element_messages", []) if m.get("name") == "ipca-classification"]
right = sum(1 for m in results if m.get("label") == m.get("true-label"))
unknown = sum(1 for m in results if m.get("unknown"))
model = json.load(open(os.path.join(out, "model.json")))
run = json.load(open(os.path.join(out, "demo-run.json")))
msgs = open(os.path.join(out, "demo-messages.txt")).read()
choice = re.search(r"lda-synth-choice .*", msgs)
played = re.findall(r"synth: lda-synth label=(\S+)", msgs)
rows = sum(1 for l in open(os.path.join(out, "synth.csv")) if l.strip() and not l.startswith("#")) - 1
servo = sum(1 for _ in open(os.path.join(out, "servo-log.csv"))) - 1
print("demo: summary")
print("  trained on     humanoidsrc's M1..M6 (labelled performances tracked by markertrack)")
if choice:
    c = choice.group(0)
    chosen = re.search(r"chosen=(\S+)", c)
    rt = re.search(r"relative-trace=(\S+)", c)
    print(f"  relative trace chose {chosen.group(1) if chosen else '?'} (J = {rt.group(1) if rt else '?'})")
print(f"  played         {', '.join(played) if played else '(no lda-synth messages)'}")
if results:
    print(f"  classified     {len(results)} new performances: {right}/{len(results)} right "
          f"({100.0 * right / len(results):.1f}%), {unknown} unknown, self-training on")
else:
    print("  classified     no ipca-classification messages: nothing was classified")
k = model.get("k", model.get("config", {}).get("k", "?"))
print(f"  eigenspace     k = {k} eigen behaviours, {model.get('n', model.get('samples', '?'))} sequences learned ({out}/model.mimic)")
print(f"  video          {out}/demo.mp4: {video_frames} frames decoded ({rows} synthesised marker frames)")
print(f"  markers        {out}/synth.csv: {rows} rows")
print(f"  servo log      {out}/servo-log.csv: {servo} servo targets (KHR-1 profile, log backend)")
print(f"  LDA state      {out}/model.lda")
if plots: print(f"  plots          {plots}")
print(f"  time           {t1 - t0:.1f} s training + synthesis, {t2 - t1:.1f} s classification (wall), status {run['status']}/{cls['status']}")
if not results or right < 0.9 * len(results):
    print("demo: error: classification failed or was far below expectations", file=sys.stderr)
    sys.exit(1)
if video_frames != rows:
    print("demo: error: the video does not have one frame per synthesised frame", file=sys.stderr)
    sys.exit(1)
PY
