#!/usr/bin/python3
"""Incremental PCA benchmark, scikit-learn's side (run by tests/bench/bench_ipca.sh).

bench_ipca_sklearn.py FILE N ROWS Q SPACE K BATCH OUT.json

Reads the float64 file written by `bench_ipca gen` (N sequences, each ROWS x Q column-major) and
feeds it to sklearn.decomposition.IncrementalPCA.partial_fit:
  spatial:        one sequence per call, its Q frames as Q samples of ROWS values (X_i^T); BATCH
                  sequences per call when BATCH > 1
  spatiotemporal: BATCH vectorised sequences per call (sklearn refuses fewer samples than
                  n_components in a call)
Only partial_fit is timed. The error of the learned model over all samples is taken against the
batch optimum of the same data as sklearn sees it (one mean over all samples), computed exactly in
two passes.
"""
import json
import resource
import sys
import time

import numpy as np
import sklearn
from sklearn.decomposition import IncrementalPCA


def status_kb(key):
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith(key):
                return int(line.split()[1])
    return -1


def main():
    if len(sys.argv) != 9:
        print(__doc__, file=sys.stderr)
        return 2
    path, n, rows, q, space, k, batch, out = sys.argv[1:]
    n, rows, q, k, batch = int(n), int(rows), int(q), int(k), int(batch)
    spatial = space == "spatial"
    d = rows if spatial else rows * q
    f = open(path, "rb")

    def read(lo, hi):
        # Sequences lo..hi as an array (hi - lo, q, rows): each X_i is column-major rows x q. Read
        # in chunks (not memory-mapped) so that peak memory is the model's, not the file's.
        f.seek(lo * rows * q * 8)
        return np.fromfile(f, dtype="<f8", count=(hi - lo) * rows * q).reshape(hi - lo, q, rows)

    def samples(lo, hi):
        block = read(lo, hi)
        return block.reshape(-1, rows) if spatial else block.reshape(hi - lo, d)

    baseline_kb = status_kb("VmRSS:")
    model = IncrementalPCA(n_components=k)
    seconds = 0.0
    hwm_tenth = -1
    chunk = max(batch, 256 // batch * batch)
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        block = read(lo, hi)
        t0 = time.perf_counter()
        for s in range(0, hi - lo, batch):
            part = block[s:s + batch]
            X = part.reshape(-1, rows) if spatial else part.reshape(part.shape[0], d)
            model.partial_fit(X)
        seconds += time.perf_counter() - t0
        if hwm_tenth < 0 and hi >= n // 10:
            hwm_tenth = status_kb("VmHWM:")
    hwm = status_kb("VmHWM:")

    # Batch optimum over the same samples with one mean, and the model's error, both exact.
    mean = np.zeros(d)
    count = 0
    for lo in range(0, n, 4096):
        X = samples(lo, min(n, lo + 4096))
        mean += X.sum(axis=0)
        count += X.shape[0]
    mean /= count
    S = np.zeros((d, d))
    for lo in range(0, n, 4096):
        X = samples(lo, min(n, lo + 4096)) - mean
        S += X.T @ X
    ev = np.linalg.eigvalsh(S)[::-1]
    optimum = float(np.clip(ev[k:], 0, None).sum())
    E = model.components_.T  # d x k, orthonormal rows in sklearn
    dm = mean - model.mean_
    pdm = dm - E @ (E.T @ dm)
    err = float(np.trace(S) - np.trace(E.T @ S @ E) + count * pdm @ pdm)
    result = {
        "side": "sklearn", "sklearn_version": sklearn.__version__, "space": space, "d": d, "k": k,
        "batch_sequences": batch, "sequences": n, "seconds": seconds,
        "sequences_per_second": n / seconds, "peak_rss_kb": hwm, "peak_rss_kb_at_tenth": hwm_tenth,
        "rss_after_imports_kb": baseline_kb,
        "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "error": err,
        "optimum": optimum, "error_ratio": err / optimum,
    }
    with open(out, "w") as f:
        json.dump(result, f)
        f.write("\n")
    print("sklearn %-14s d=%-5d k=%d %4d sequences/call %9.0f seq/s  peak %6d kB (%d at n/10)"
          "  error/optimum %.8f" % (space, d, k, batch, n / seconds, hwm, hwm_tenth, err / optimum))
    return 0


if __name__ == "__main__":
    sys.exit(main())
