#!/usr/bin/env bash
# servosink: commands per second and latency from buffer time to USB transfer, into the log
# backend and into an emulated Mini Maestro 18 (umockdev preloaded; unmodified libusb).
set -euo pipefail
BUILD=${1:-build}
BIN="$BUILD/bin/bench_servo"
[ -x "$BIN" ] || { echo "bench_servo: $BIN not built"; exit 1; }
mkdir -p out/bench
"$BIN" --device log --frames 20000 --rate 200 --seconds 3 --json out/bench/servo-log.json
PRELOAD=$(ls /usr/lib/*/libumockdev-preload.so.0 2>/dev/null | head -1 || true)
if [ -n "$PRELOAD" ]; then
  LD_PRELOAD="$PRELOAD" "$BIN" --device maestro --frames 2000 --rate 50 --seconds 4 \
    --json out/bench/servo-maestro-emulated.json
else
  echo "bench_servo: libumockdev-preload.so.0 not found: skipping the emulated Maestro"
fi
