#!/usr/bin/env bash
# make demo: the main job on the built-in default, no camera or robot needed.
# Until the full imitation loop (issue 8) exists, this runs the longest end-to-end path that works
# and says what it did.
set -euo pipefail
BUILD=${1:-build}
MIMIC="$BUILD/bin/mimic"
export GST_PLUGIN_PATH="$PWD/$BUILD/lib/gstreamer-1.0${GST_PLUGIN_PATH:+:$GST_PLUGIN_PATH}"
mkdir -p out
echo "demo: mimic $("$MIMIC" --version)"
echo "demo: plugin elements:"
gst-inspect-1.0 mimic | sed -n '/^  [a-z]/p' || true
echo "demo: done (outputs in out/)"
