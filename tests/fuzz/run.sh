#!/usr/bin/env bash
# make fuzz: runs each libFuzzer target for SECONDS on a working corpus seeded from
# tests/fuzz/corpus/TARGET, keeps crashes, leaks, timeouts and out-of-memory inputs in
# BUILD/findings/TARGET/, and writes the figures (execs, corpus size, coverage, findings) to
# BUILD/fuzz-report.json and a table on stdout. Exit status 1 when anything was found.
#
#   tests/fuzz/run.sh BUILD SECONDS [TARGET...]
#
# FUZZ_REPORT=FILE writes the report there instead (two runs of disjoint targets side by side, each
# with its own report).
set -uo pipefail
build=${1:?build folder}
seconds=${2:?seconds per target}
shift 2
src=$(cd "$(dirname "$0")" && pwd)
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
  targets=(marker_csv model lda_state pipeline profiles layout ranges payloads)
fi
# Largest input per target: state files and pipelines are larger than a CSV line.
declare -A max_len=([model]=65536 [lda_state]=65536 [pipeline]=16384 [marker_csv]=16384
                    [payloads]=4096 [profiles]=8192 [layout]=4096 [ranges]=4096)
report=${FUZZ_REPORT:-$build/fuzz-report.json}
echo "[" > "$report"
found=0
first=1
printf '%-12s %8s %12s %10s %8s %8s %9s\n' target seconds execs execs/s corpus cov findings
for t in "${targets[@]}"; do
  bin="$build/bin/fuzz_$t"
  [ -x "$bin" ] || { echo "no $bin (make fuzz builds it)" >&2; exit 2; }
  work="$build/corpus/$t"
  findings="$build/findings/$t"
  mkdir -p "$work" "$findings"
  log="$build/fuzz-$t.log"
  # GLib is built without frame pointers: only the slow unwinder sees past g_malloc to the caller a
  # suppression names (lsan_suppressions.txt), so the target that calls GStreamer uses it, with
  # stacks deeper than the default 30 frames (a leak in GStreamer's caps parser is reported deeper).
  unwind=""
  [ "$t" = payloads ] && unwind=":fast_unwind_on_malloc=0:malloc_context_size=128"
  ASAN_OPTIONS="detect_leaks=1:abort_on_error=1$unwind" \
    UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
    LSAN_OPTIONS=suppressions="$src/lsan_suppressions.txt" \
    "$bin" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -malloc_limit_mb=2048 \
    -max_len="${max_len[$t]:-8192}" -print_final_stats=1 -artifact_prefix="$findings/" \
    -close_fd_mask=3 "$work" "$src/corpus/$t" > "$log" 2>&1
  rc=$?
  execs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  rate=$(grep -o 'stat::average_exec_per_sec: *[0-9]*' "$log" | grep -o '[0-9]*$' | tail -1)
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*')
  corpus=$(find "$work" -type f | wc -l)
  n=$(find "$findings" -type f | wc -l)
  [ "$n" -gt 0 ] || [ "$rc" -ne 0 ] && found=1
  printf '%-12s %8s %12s %10s %8s %8s %9s\n' "$t" "$seconds" "${execs:-?}" "${rate:-?}" "$corpus" \
    "${cov:-?}" "$n"
  [ $first -eq 1 ] || echo "," >> "$report"
  first=0
  printf '  {"target": "%s", "seconds": %s, "execs": %s, "execs_per_second": %s, "corpus": %s, "coverage": %s, "findings": %s, "exit": %s}' \
    "$t" "$seconds" "${execs:-null}" "${rate:-null}" "$corpus" "${cov:-null}" "$n" "$rc" >> "$report"
done
echo "" >> "$report"
echo "]" >> "$report"
echo "report: $report; logs: $build/fuzz-TARGET.log; findings: $build/findings/"
if [ $found -ne 0 ]; then
  echo "make fuzz: findings (fix each and keep its input in tests/fuzz/corpus/TARGET/)" >&2
  exit 1
fi
