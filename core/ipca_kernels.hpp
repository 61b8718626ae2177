// Inner loops of the incremental PCA that dominate its cost, compiled for the best vector unit of
// the machine at run time (GCC function multi-versioning), with plain pointers so that no Eigen
// type is compiled twice with different flags.
#pragma once

namespace mimic::detail {

// S(i, j) += sum_t G(i, t) G(j, t) for i >= j (the lower triangle), S column-major n x n with
// leading dimension lds, G column-major n x b with leading dimension ldg.
void syrk_lower(double* S, long lds, const double* G, long ldg, long n, long b);

}  // namespace mimic::detail
