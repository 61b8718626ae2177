#!/usr/bin/env bash
# Segmentation, sequence preparation and seqbuffer throughput; prepare() on MSR Action3D 2D.
set -euo pipefail
BUILD=${1:-build}
mkdir -p out/bench
"$BUILD/bin/bench_seq" "${MIMIC_SHARED_DIR:-../shared}/data/msr-action3d-2d" | tee out/bench/seq.md
