#include "core/ipca_kernels.hpp"

namespace mimic::detail {

namespace {

// Four sample columns per pass over a column of S: four multiply-adds per load and store of S.
[[gnu::target_clones("avx512f", "avx2", "default")]] void syrk_lower_impl(
    double* __restrict S, long lds, const double* __restrict G, long ldg, long n, long b) {
  for (long j = 0; j < n; ++j) {
    double* __restrict s = S + j * lds;
    long t = 0;
    for (; t + 4 <= b; t += 4) {
      const double* __restrict g0 = G + t * ldg;
      const double* __restrict g1 = g0 + ldg;
      const double* __restrict g2 = g1 + ldg;
      const double* __restrict g3 = g2 + ldg;
      const double a0 = g0[j], a1 = g1[j], a2 = g2[j], a3 = g3[j];
      for (long i = j; i < n; ++i) s[i] += a0 * g0[i] + a1 * g1[i] + a2 * g2[i] + a3 * g3[i];
    }
    for (; t < b; ++t) {
      const double* __restrict g = G + t * ldg;
      const double a = g[j];
      for (long i = j; i < n; ++i) s[i] += a * g[i];
    }
  }
}

}  // namespace

void syrk_lower(double* S, long lds, const double* G, long ldg, long n, long b) {
  syrk_lower_impl(S, lds, G, ldg, n, b);
}

}  // namespace mimic::detail
