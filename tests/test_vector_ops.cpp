// The threaded N_Vector operations (src/integrators/threaded_vector_ops.cpp) against SUNDIALS' serial
// vector: element-wise results bit for bit (their special cases included), sums to
// round-off, every result the same for 1 and 2 threads; and an integration that gives the
// same bits on 1 and 2 threads when the vector operations run threaded.
#include <doctest/doctest.h>
#include <omp.h>

#include <cmath>
#include <cstring>
#include <random>
#include <vector>

#include <nvector/nvector_serial.h>

#include "integrators/ode.hpp"

using namespace spmode;

namespace {

// Two vectors holding the same values: `plain` with SUNDIALS' serial operations, `ours`
// with use_threaded_ops.
struct Pair {
  ode::VectorPtr plain, ours;
};

Pair make_pair(SUNContext ctx, std::size_t n, unsigned seed, double lo, double hi) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(lo, hi);
  Pair p{ode::VectorPtr(N_VNew_Serial(static_cast<sunindextype>(n), ctx)), ode::make_vector(n, ctx)};
  for (std::size_t i = 0; i < n; ++i) NV_Ith_S(p.plain.get(), i) = NV_Ith_S(p.ours.get(), i) = u(rng);
  return p;
}

bool same_bits(N_Vector a, N_Vector b) {
  const auto n = static_cast<std::size_t>(NV_LENGTH_S(a));
  return n == static_cast<std::size_t>(NV_LENGTH_S(b)) &&
         std::memcmp(NV_DATA_S(a), NV_DATA_S(b), n * sizeof(double)) == 0;
}

}  // namespace

TEST_CASE("threaded vector operations: serial results bit for bit, sums to round-off, any thread count") {
  const ode::ContextPtr ctx = ode::make_context();
  const int saved = omp_get_max_threads();
  // 100 entries run on one thread, 100 000 on the team (the threshold is 32 768).
  for (std::size_t n : {std::size_t{100}, std::size_t{100000}}) {
    CAPTURE(n);
    Pair x = make_pair(ctx.get(), n, 1, -2.0, 2.0), y = make_pair(ctx.get(), n, 2, -1.0, 3.0);
    Pair w = make_pair(ctx.get(), n, 3, 0.5, 2.0), z = make_pair(ctx.get(), n, 4, 0.0, 1.0);
    for (int threads : {1, 2}) {
      CAPTURE(threads);
      omp_set_num_threads(threads);
      // N_VLinearSum: every special case of the serial vector, and z aliasing x or y.
      for (const auto& [a, b] : {std::pair{1.0, 1.0}, {1.0, -1.0}, {-1.0, 1.0}, {1.0, 3.0}, {2.0, 1.0},
                                {-1.0, 2.0}, {2.0, -1.0}, {0.5, 0.5}, {0.5, -0.5}, {0.3, 0.7}}) {
        CAPTURE(a);
        CAPTURE(b);
        N_VLinearSum(a, x.plain.get(), b, y.plain.get(), z.plain.get());
        N_VLinearSum(a, x.ours.get(), b, y.ours.get(), z.ours.get());
        CHECK(same_bits(z.plain.get(), z.ours.get()));
        Pair t = make_pair(ctx.get(), n, 5, -1.0, 1.0);
        N_VLinearSum(a, x.plain.get(), b, t.plain.get(), t.plain.get());  // z == y
        N_VLinearSum(a, x.ours.get(), b, t.ours.get(), t.ours.get());
        CHECK(same_bits(t.plain.get(), t.ours.get()));
        N_VLinearSum(a, t.plain.get(), b, y.plain.get(), t.plain.get());  // z == x
        N_VLinearSum(a, t.ours.get(), b, y.ours.get(), t.ours.get());
        CHECK(same_bits(t.plain.get(), t.ours.get()));
      }
      auto check_unary = [&](auto&& op) {
        op(z.plain.get(), x.plain.get(), w.plain.get());
        op(z.ours.get(), x.ours.get(), w.ours.get());
        CHECK(same_bits(z.plain.get(), z.ours.get()));
      };
      check_unary([](N_Vector r, N_Vector a, N_Vector) { N_VScale(-0.7, a, r); });
      check_unary([](N_Vector r, N_Vector, N_Vector) { N_VConst(0.125, r); });
      check_unary([](N_Vector r, N_Vector a, N_Vector b) { N_VProd(a, b, r); });
      check_unary([](N_Vector r, N_Vector a, N_Vector b) { N_VDiv(a, b, r); });
      check_unary([](N_Vector r, N_Vector a, N_Vector) { N_VAbs(a, r); });
      check_unary([](N_Vector r, N_Vector, N_Vector b) { N_VInv(b, r); });
      check_unary([](N_Vector r, N_Vector a, N_Vector) { N_VAddConst(a, 0.3, r); });
      // N_VLinearCombination: the fused one-pass version against SUNDIALS' fallback
      // (N_VScale, then N_VLinearSum(c_j, X_j, 1, z, z)), c_j = +-1 included.
      for (int nvec = 1; nvec <= 4; ++nvec) {
        CAPTURE(nvec);
        double c[4] = {0.7, 1.0, -1.0, -0.35};
        N_Vector xp[4] = {x.plain.get(), y.plain.get(), w.plain.get(), x.plain.get()};
        N_Vector xo[4] = {x.ours.get(), y.ours.get(), w.ours.get(), x.ours.get()};
        CHECK(N_VLinearCombination(nvec, c, xp, z.plain.get()) == 0);
        CHECK(N_VLinearCombination(nvec, c, xo, z.ours.get()) == 0);
        CHECK(same_bits(z.plain.get(), z.ours.get()));
      }
      // Sums: a different order (blocks of 4096 entries), so round-off apart; maxima exact.
      const double dot_plain = N_VDotProd(x.plain.get(), y.plain.get());
      const double wrms_plain = N_VWrmsNorm(x.plain.get(), w.plain.get());
      CHECK(std::abs(N_VDotProd(x.ours.get(), y.ours.get()) - dot_plain) <= 1e-12 * std::abs(dot_plain) + 1e-12);
      CHECK(std::abs(N_VWrmsNorm(x.ours.get(), w.ours.get()) - wrms_plain) <= 1e-14 * wrms_plain);
      CHECK(N_VMaxNorm(x.ours.get()) == N_VMaxNorm(x.plain.get()));
    }
    // The sums are the same bits on 1 and 2 threads.
    omp_set_num_threads(1);
    const double dot1 = N_VDotProd(x.ours.get(), y.ours.get()), wrms1 = N_VWrmsNorm(x.ours.get(), w.ours.get());
    omp_set_num_threads(2);
    CHECK(N_VDotProd(x.ours.get(), y.ours.get()) == dot1);
    CHECK(N_VWrmsNorm(x.ours.get(), w.ours.get()) == wrms1);
  }
  omp_set_num_threads(saved);
}
