#!/usr/bin/env bash
# Incremental PCA: mimic against scikit-learn's IncrementalPCA on the same float64 data file
# (docs/benchmarks.md, "Incremental PCA vs scikit-learn"). Usage: bench_ipca.sh [BUILD_DIR]
# Environment: MIMIC_BENCH_IPCA_N (sequences, default 100000), MIMIC_BENCH_IPCA_SKLEARN_N1280
# (sequences fed to sklearn at d = 1280 and at batches of 128 and 256, default 20000), MIMIC_BENCH_IPCA_KEEP_DATA=1 keeps the
# data files (about 1.3 GB at the default size).
set -euo pipefail
BUILD=${1:-build}
OUT=out/bench
BIN=$BUILD/bin/bench_ipca
PY=/usr/bin/python3
SK=tests/bench/bench_ipca_sklearn.py
N=${MIMIC_BENCH_IPCA_N:-100000}
N1280_SK=${MIMIC_BENCH_IPCA_SKLEARN_N1280:-20000}
CORES=$(nproc)
# Both sides single-threaded: mimic is, and numpy's BLAS is told to be.
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p "$OUT"
rm -f "$OUT"/ipca_*.json
D352="$OUT/ipca_data_11x2x16.f64"
D1280="$OUT/ipca_data_20x2x32.f64"
echo "ipca: machine: $CORES cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | xargs), load $(cut -d' ' -f1-3 /proc/loadavg)"
echo "ipca: writing $N sequences of 11 markers x 2 x 16 frames to $D352"
"$BIN" gen "$D352" "$N" 22 16 1

echo "ipca: spatial, d = 22 (X_i 22 x 16), k = 8"
"$BIN" run "$D352" "$N" 22 16 spatial 8 exact 8 1 0 "$OUT/ipca_mimic_spatial22_exact.json"
"$BIN" run "$D352" "$N" 22 16 spatial 8 exact 8 1 1 "$OUT/ipca_mimic_spatial22_exact_coeffs.json"
"$BIN" run "$D352" "$N" 22 16 spatial 8 exact 8 0 1 "$OUT/ipca_mimic_spatial22_exact_eager.json"
"$PY" "$SK" "$D352" "$N" 22 16 spatial 8 1 "$OUT/ipca_sklearn_spatial22_b1.json"

echo "ipca: spatio-temporal, d = 352, k = 8"
"$BIN" run "$D352" "$N" 22 16 spatiotemporal 8 exact 8 1 0 "$OUT/ipca_mimic_st352_exact.json"
"$BIN" run "$D352" "$N" 22 16 spatiotemporal 8 truncated 8 1 0 "$OUT/ipca_mimic_st352_truncated.json"
"$BIN" run "$D352" "$N" 22 16 spatiotemporal 8 truncated 1 1 0 "$OUT/ipca_mimic_st352_truncated_b1.json"
for b in 8 16 32 64; do
  "$PY" "$SK" "$D352" "$N" 22 16 spatiotemporal 8 "$b" "$OUT/ipca_sklearn_st352_b$b.json"
done
# Larger batches are slower per sequence in sklearn (its SVD grows with the batch): fewer sequences.
for b in 128 256; do
  "$PY" "$SK" "$D352" "$N1280_SK" 22 16 spatiotemporal 8 "$b" "$OUT/ipca_sklearn_st352_b$b.json"
done

echo "ipca: writing $N sequences of 20 markers x 2 x 32 frames to $D1280"
"$BIN" gen "$D1280" "$N" 40 32 2
echo "ipca: spatio-temporal, d = 1280, k = 8 (sklearn on the first $N1280_SK sequences)"
"$BIN" run "$D1280" "$N" 40 32 spatiotemporal 8 truncated 8 1 0 "$OUT/ipca_mimic_st1280_truncated.json"
"$BIN" run "$D1280" "$N1280_SK" 40 32 spatiotemporal 8 truncated 8 1 0 "$OUT/ipca_mimic_st1280_truncated_small.json"
"$BIN" run "$D1280" "$N1280_SK" 40 32 spatiotemporal 8 exact 8 1 0 "$OUT/ipca_mimic_st1280_exact_small.json"
for b in 8 64; do
  "$PY" "$SK" "$D1280" "$N1280_SK" 40 32 spatiotemporal 8 "$b" "$OUT/ipca_sklearn_st1280_b$b.json"
done

"$PY" - "$OUT" <<'PYEOF'
import glob, json, os, sys
out = sys.argv[1]
rows = [json.load(open(p)) for p in sorted(glob.glob(os.path.join(out, "ipca_*.json")))]
keys = ["side", "space", "d", "k", "solver", "block", "lazy", "keep_coefficients", "batch_sequences",
        "sequences", "sequences_per_second", "peak_rss_kb_at_tenth", "peak_rss_kb", "error_ratio"]
with open(os.path.join(out, "ipca.csv"), "w") as f:
    f.write(",".join(keys) + "\n")
    for r in rows:
        f.write(",".join(str(r.get(k, "")) for k in keys) + "\n")
print("ipca: summary in %s/ipca.csv" % out)
PYEOF
if [ "${MIMIC_BENCH_IPCA_KEEP_DATA:-0}" != 1 ]; then rm -f "$D352" "$D1280"; fi
