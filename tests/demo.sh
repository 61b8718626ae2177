#!/usr/bin/env bash
# make demo: no camera, no robot. Two shipped pipelines that share the model files in out/:
#   1. pipelines/demo-train.yaml  learn from labelled performances (ipca model + lda-synth state)
#   2. pipelines/demo.yaml        classify new performances while learning from them (ipca
#                                 self-train; lda-synth learns ipca's decisions), then synthesise
#                                 M2+M5 and the relative-trace choice from what was learned
# then checks the outputs, draws plots and prints a short summary.
# Usage: tests/demo.sh [BUILD_DIR]   (outputs in out/)
set -euo pipefail
BUILD=${1:-build}
MIMIC="$BUILD/bin/mimic"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
OUT=out
PY=/usr/bin/python3  # Debian's python; a pyenv python3 on PATH is not always set up
GATE=0.5             # demo.yaml's self-training gate (gate-min-relative-margin); drawn on the plot
mkdir -p "$OUT"
rm -rf "$OUT/demo.mp4" "$OUT/synth.csv" "$OUT/servo-log.csv" "$OUT/model.lda" "$OUT/model.mimic" \
  "$OUT/model-train.lda" "$OUT/plots"
echo "demo: mimic $("$MIMIC" --version)"
now() { date +%s.%N; }

t0=$(now)
echo "demo: step 1/2: training on humanoidsrc's labelled M1..M6 (pipelines/demo-train.yaml)"
"$MIMIC" run pipelines/demo-train.yaml --set "out=$OUT" -q --json "$OUT/train-run.json"
"$MIMIC" model show "$OUT/model.mimic" --json "$OUT/model-train.json" >/dev/null
cp "$OUT/model.lda" "$OUT/model-train.lda"  # the class statistics before self-training
"$MIMIC" model show "$OUT/model-train.lda" --json "$OUT/model-train-lda.json" >/dev/null
t1=$(now)

echo "demo: step 2/2: classifying new performances while learning, then synthesising (pipelines/demo.yaml)"
"$MIMIC" run pipelines/demo.yaml --set "out=$OUT" --set "gate=$GATE" -q --json "$OUT/demo-run.json"
"$MIMIC" model show "$OUT/model.mimic" --json "$OUT/model.json" >/dev/null
"$MIMIC" model show "$OUT/model.lda" --json "$OUT/model-lda.json" >/dev/null
t2=$(now)

# Frames of the video as decoded by GStreamer (not what the muxer was given).
decode="$OUT/.decode.yaml"
printf 'params: {in: {path: true}}\nlaunch: filesrc location=${in} ! qtdemux ! avdec_h264 ! fakesink name=frames\n' >"$decode"
"$MIMIC" run "$decode" --set "in=$OUT/demo.mp4" -q --json "$OUT/.decode.json" >/dev/null
rm -f "$decode"
video_frames=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["sinks"]["frames"])' "$OUT/.decode.json")
rm -f "$OUT/.decode.json"
t3=$(now)

# Summary and checks; writes out/classification.csv for the plots.
"$PY" - "$OUT" "$t0" "$t1" "$t2" "$t3" "$video_frames" <<'PY'
import json, os, sys
out = sys.argv[1]
t0, t1, t2, t3 = (float(x) for x in sys.argv[2:6])
video_frames = int(sys.argv[6])
load = lambda name: json.load(open(os.path.join(out, name)))

def lda_counts(name):
    """Per-class sequence counts n_i of an LDA state, from `mimic model show FILE --json`."""
    return {c["label"]: c["n"] for c in load(name)["classes"]}

train_run, run = load("train-run.json"), load("demo-run.json")
m_train, m_after = load("model-train.json"), load("model.json")
msgs = run.get("element_messages", [])
results = [m for m in msgs if m.get("name") == "ipca-classification"]
choice = next((m for m in msgs if m.get("name") == "lda-synth-choice"), None)
played = [m["label"] for m in msgs if m.get("name") == "lda-synth"]
right = sum(1 for m in results if m.get("label") == m.get("true-label"))
unknown = sum(1 for m in results if m.get("unknown"))
learned = [m for m in results if m.get("learned")]
learned_right = sum(1 for m in learned if m.get("label") == m.get("true-label"))
lda_before = lda_counts("model-train-lda.json")
lda_after = lda_counts("model-lda.json")
added = {c: lda_after.get(c, 0) - lda_before.get(c, 0) for c in lda_after}
ipca_added = {}
for m in learned:
    ipca_added[m["label"]] = ipca_added.get(m["label"], 0) + 1

with open(os.path.join(out, "classification.csv"), "w") as f:
    f.write("index,time_s,distance,margin,relative_margin,right,learned\n")
    for i, m in enumerate(results):
        d, g = m.get("distance", 0), m.get("margin", 0)
        f.write(f"{i + 1},{m.get('running-time', 0) / 1e9:.3f},{d:.6g},{g:.6g},"
                f"{g / (d + g) if d + g > 0 else 0:.4f},{int(m.get('label') == m.get('true-label'))},"
                f"{int(bool(m.get('learned')))}\n")

def stream(r):
    """What seqbuffer cut (its messages): sequences kept, dropped, and the end of the last one (s),
    which is about the length of the performer's video."""
    segs = [m for m in r.get("element_messages", []) if m.get("name") == "seqbuffer"]
    kept = sum(1 for m in segs if m.get("kept"))
    end = max((m.get("running-time", 0) + m.get("duration", 0) for m in segs), default=0) / 1e9
    return kept, len(segs) - kept, end

def rows(path):
    n = sum(1 for l in open(path) if l.strip() and not l.startswith("#"))
    return n - 1  # the column header
synth_rows = rows(os.path.join(out, "synth.csv"))
servo = rows(os.path.join(out, "servo-log.csv"))
n_train = m_train["updates"]
kept1, dropped1, video1 = stream(train_run)
kept2, dropped2, video2 = stream(run)
print("demo: summary")
print(f"  trained        {n_train} labelled performances of M1..M6, {video1:.0f} s of video "
      f"(ipca: k = {m_train['k']} eigen behaviours of {m_train['dimension']} dimensions; "
      f"lda-synth: {sum(lda_before.values())} sequences in {len(lda_before)} classes)")
if results:
    print(f"  classified     {len(results)} new performances ({video2:.0f} s of video) while learning: "
          f"{right}/{len(results)} right ({100.0 * right / len(results):.1f}%), {unknown} unknown")
    print(f"  self-trained   ipca learned {len(learned)} of them as the class it found "
          f"({learned_right} right); lda-synth learned the same {sum(added.values())} "
          f"(learn-from=classification, true labels never used)")
else:
    print("  classified     no ipca-classification messages: nothing was classified")
print(f"  eigenspace     k = {m_after['k']} eigen behaviours of {m_after['dimension']} dimensions "
      f"after {m_after['updates']} sequences ({out}/model.mimic)")
if choice:
    print(f"  relative trace chose {choice.get('chosen', '?')} of {choice.get('classes', '?')} "
          f"(J = {choice.get('relative-trace', float('nan')):.4g}), from the statistics after self-training")
print(f"  synthesised    {', '.join(played) if played else '(no lda-synth messages)'}")
print(f"  video          {out}/demo.mp4: {video_frames} frames decoded ({synth_rows} synthesised frames)")
print(f"  markers        {out}/synth.csv: {synth_rows} rows")
print(f"  servo log      {out}/servo-log.csv: {servo} servo targets (KHR-1 profile, log backend)")
print(f"  models         {out}/model.mimic (ipca), {out}/model.lda (lda-synth; before self-training: "
      f"{out}/model-train.lda)")
def rate(video, r):  # video frames (30 fps) per second of the run's wall time
    w = r.get("wall_time_s") or 0
    return f"~{video * 30 / w:.0f} video frames/s" if w > 0 else "?"
print(f"  time           {t1 - t0:.1f} s training ({rate(video1, train_run)}), "
      f"{t2 - t1:.1f} s classifying + self-training + synthesis ({rate(video2, run)}), "
      f"{t3 - t2:.1f} s checking; {t3 - t0:.1f} s in all (wall, {os.cpu_count()} cores)")
if dropped1 or dropped2:
    print(f"  dropped        seqbuffer dropped {dropped1} + {dropped2} segments (their messages: {out}/train-run.json, demo-run.json)")
problems = []
if train_run["status"] != "eos" or run["status"] != "eos":
    problems.append(f"a pipeline did not finish: {train_run['status']}/{run['status']}")
if not results or right < 0.9 * len(results):
    problems.append("classification failed or was far below expectations")
if added != {c: ipca_added.get(c, 0) for c in added} or sum(added.values()) != len(learned):
    problems.append(f"lda-synth did not learn exactly ipca's decisions: {added} vs {ipca_added}")
if m_after["updates"] != n_train + len(learned):
    problems.append("the ipca model does not hold the self-trained sequences")
if not choice or len(played) != 1 + int(choice.get("count", 0)):
    problems.append("the synthesis did not play the blend and the chosen behaviours")
if video_frames != synth_rows or synth_rows == 0:
    problems.append("the video does not have one frame per synthesised frame")
for p in problems:
    print(f"demo: error: {p}", file=sys.stderr)
sys.exit(1 if problems else 0)
PY

# Plots (gnuplot) from the demo's own outputs, drawn as a figure for a paper would be: every
# category in the legend has points, the gate is drawn, behaviour boundaries are shaded and
# named, colours are a colour-blind-safe palette (Okabe-Ito) with distinct dash patterns and
# point shapes, servo channels carry their joint names, labels print as written (noenhanced).
if command -v gnuplot >/dev/null; then
  mkdir -p "$OUT/plots"
  "$PY" - "$OUT" "$GATE" pipelines/profiles/khr1-rcb1.yaml >"$OUT/plots/plots.gp" <<'PY'
import csv, os, re, sys
out, gate, profile = sys.argv[1], float(sys.argv[2]), sys.argv[3]
plots = os.path.join(out, "plots")
# Okabe & Ito (2008) colour-blind-safe colours.
# Okabe-Ito's yellow is left out: too light for lines on white.
colours = ["#0072B2", "#D55E00", "#009E73", "#CC79A7", "#E69F00", "#56B4E9", "#000000"]
print('set terminal pngcairo size 960,540 font "sans,11" noenhanced' if os.system(
    'gnuplot -e "set terminal" 2>&1 | grep -q pngcairo') == 0 else
    'set terminal png size 960,540 noenhanced')
print('set datafile separator ","')
print('set grid ytics lc rgb "#dddddd"')
print('set border 3; set xtics nomirror; set ytics nomirror')
print('set lmargin 12; set rmargin 4')

# The legend below the plot, a line of space between it and the x label.
KEY = 'set key below center horizontal Left reverse height 1'

def q(s):  # a gnuplot string literal
    return '"' + s.replace('\\', '\\\\').replace('"', '\\"') + '"'

# 1. Self-training: each decision's relative margin, the gate, learned or not, right or not.
rows = list(csv.DictReader(open(os.path.join(out, "classification.csv"))))
cats = [("right, learned", "1", "1", "pt 7 ps 1.2", colours[0]),
        ("wrong, learned", "0", "1", "pt 2 ps 1.6 lw 2", colours[1]),
        ("right, not learned (below the gate)", "1", "0", "pt 6 ps 1.4 lw 1.5", colours[2]),
        ("wrong, not learned (below the gate)", "0", "0", "pt 4 ps 1.4 lw 1.5", colours[3])]
print(f'set output {q(os.path.join(plots, "self-training.png"))}')
print(f'set title {q(f"Classified while learning: {len(rows)} new performances")}')
print('set xlabel "performance, in stream order"')
print('set ylabel "relative margin (margin / runner-up distance)"')
print(f'set xrange [0:{max(len(rows), 1) + 1}]; set yrange [0:1]')
print(KEY)
print(f'set arrow 1 from graph 0, first {gate} to graph 1, first {gate} nohead dt 2 lw 2 lc rgb "#555555"')
print(f'set label 1 {q(f"gate {gate:g}: learned at or above")} at graph 0.99, first {gate} right offset 0,0.7 tc rgb "#555555" front')
terms = []
for name, right, learned, style, colour in cats:
    n = sum(1 for r in rows if r["right"] == right and r["learned"] == learned)
    if n == 0:
        continue
    terms.append(f'"{os.path.join(out, "classification.csv")}" every ::1 using 1:($6=={right} && $7=={learned} ? $5 : 1/0) '
                 f'with points {style} lc rgb "{colour}" title {q(f"{name} ({n})")}')
print("plot " + ", \\\n     ".join(terms) if terms else 'plot 2 notitle')
print('unset arrow 1; unset label 1; set xrange [*:*]; set yrange [*:*]')

# Behaviour spans of a marker CSV's label column: [(start, end, label)].
def spans(path, time_col=0, label_col=1):
    out_spans, lab, t0, last = [], None, 0.0, 0.0
    with open(path) as f:
        rd = csv.reader(l for l in f if not l.startswith("#"))
        next(rd)
        for row in rd:
            t, l = float(row[time_col]), row[label_col]
            if l != lab:
                if lab:
                    out_spans.append((t0, t, lab))
                lab, t0 = l, t
            last = t
    if lab:
        out_spans.append((t0, last, lab))
    return out_spans

def shade(sp):
    # Alternate light greys under each behaviour, its name at the top; "rest" and transitions
    # (unlabelled) are left white.
    n = 0
    for i, (a, b, l) in enumerate(sp):
        if l in ("", "rest"):
            continue
        n += 1
        grey = "#e8e8e8" if n % 2 else "#f4f4f4"
        print(f'set object {i + 1} rect from first {a}, graph 0 to first {b}, graph 1 behind '
              f'fc rgb "{grey}" fs solid noborder')
        print(f'set label {i + 10} {q(l)} at first {(a + b) / 2}, graph 0.97 center front')

def unshade(sp):
    for i in range(len(sp)):
        print(f'unset object {i + 1}; unset label {i + 10}')

# 2. Synthesised markers: heights of the hands and feet, behaviours shaded.
synth = os.path.join(out, "synth.csv")
with open(synth) as f:
    header = next(l for l in f if not l.startswith("#")).strip().split(",")
sp = spans(synth)
print(f'set output {q(os.path.join(plots, "synth-markers.png"))}')
print('set title "Synthesised behaviours: M2+M5, then the relative trace\'s choice"')
print('set xlabel "time (s)"; set ylabel "image y (px; up is smaller)"')
print('set yrange [*:*] reverse')
print(KEY)
shade(sp)
markers = ["r_hand", "l_hand", "r_foot", "l_foot"]
terms = []
for i, m in enumerate(markers):
    if f"{m}.y" not in header:
        continue
    col = header.index(f"{m}.y") + 1
    terms.append(f'"{synth}" every ::1 using 1:{col} with lines lw 2 dt {i + 1} lc rgb "{colours[i]}" title {q(f"{m}.y")}')
print("plot " + ", \\\n     ".join(terms))
unshade(sp)
print('set yrange [*:*] noreverse')

# 3. Servo targets: one line per joint that moves, named from the robot profile.
names, chan = {}, None
for line in open(profile):
    m = re.match(r"\s*-\s*name:\s*(\S+)", line)
    if m:
        chan = m.group(1)
        continue
    m = re.match(r"\s*channel:\s*(\d+)", line)
    if m and chan:
        names[int(m.group(1))] = chan
        chan = None
servo = os.path.join(out, "servo-log.csv")
targets, at = {}, {}
with open(servo) as f:
    rd = csv.reader(l for l in f if not l.startswith("#"))
    next(rd)
    for row in rd:
        t, c, v = float(row[0]), int(row[1]), float(row[2])
        targets.setdefault(c, []).append(v)
        at.setdefault(t, {})[c] = v
moving = [c for c in sorted(targets) if max(targets[c]) - min(targets[c]) > 1.0][:7]
# One row per time, one column per joint (the log has a row per channel and step).
wide = os.path.join(plots, "servo-targets.csv")
with open(wide, "w") as f:
    f.write("time," + ",".join(str(c) for c in moving) + "\n")
    for t in sorted(at):
        f.write(f"{t}," + ",".join(str(at[t].get(c, "NaN")) for c in moving) + "\n")
print(f'set output {q(os.path.join(plots, "servo-targets.png"))}')
print('set title "KHR-1 servo targets of the synthesised behaviours (log backend)"')
print('set xlabel "time (s)"; set ylabel "target (degrees)"')
print(KEY)
shade(sp)
# After the last behaviour servosink takes the robot home at the end of the stream (on-eos=home).
end, last = max((b for _, b, _ in sp), default=0.0), max(at, default=0.0)
if last > end + 0.2:
    print(f'set label 9 "home" at first {(end + last) / 2}, graph 0.97 center front')
terms = []
for i, c in enumerate(moving):
    label = f"{names.get(c, 'channel ' + str(c))} (ch {c})"
    terms.append(f'"{wide}" every ::1 using 1:{i + 2} with lines lw 2 dt {i % 5 + 1} '
                 f'lc rgb "{colours[i]}" title {q(label)}')
print("plot " + ", \\\n     ".join(terms) if terms else 'plot 2 notitle')
unshade(sp)
print('unset label 9')
PY
  gnuplot "$OUT/plots/plots.gp"
  echo "  plots          $OUT/plots/self-training.png $OUT/plots/synth-markers.png $OUT/plots/servo-targets.png"
else
  echo "  plots          none (gnuplot is not installed: make deps installs gnuplot-nox)"
fi
