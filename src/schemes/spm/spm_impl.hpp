#pragma once
// The pair loops below are `omp simd` loops. GCC if-converts their comparisons (minimum
// image, max(0, x), support tests) into vector selects and vectorises sqrt only when FP
// operations may be assumed not to trap. That changes no computed value (no reassociation,
// no contraction); spmode never enables FP traps. (The AVX-512 functions below do contract
// a*b + c into FMAs, GCC's default where the target has FMA: their results differ from the
// portable loops' by round-off, and are deterministic.) Set before any include so every inlined
// helper gets the same option. (sqrt stays scalar in `omp simd` loops even with
// no-math-errno set this way, hence sqrt_and_inverse below.)
#pragma GCC optimize("no-trapping-math")
// Private to the SPM implementation: the class template Spm<K, D> behind make_spm().
// Included only by src/spm_<kernel>.cpp, each of which instantiates one kernel in 1-3D.
// Equations: METHOD.md §2 and docs/spm.md (code units, mu0 = 1).
#include <omp.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif
// x86-64 with GCC: the density passes and the force loop also have AVX-512 versions,
// chosen at run time (simd_dispatch.hpp, SpmOptions::portable_force_loop).
#include "core/simd_dispatch.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <limits>
#include <memory>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "spmode/core/box.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/neighbours/neighbours.hpp"
#include "spmode/schemes/spm/spm.hpp"
#include "sph/parallel_threshold.hpp"

namespace spmode::spm_detail {

inline double sq(double x) { return x * x; }

// Everything the pair loops read about a neighbour b, packed in two cache lines.
// dW/dr(r, h) = sigma h^-(D+1) f'(r/h) is evaluated as f'(r hinv) times a per-particle
// factor, so no division by h happens per pair.
struct alignas(64) ParticleData {
  // line 1: what the density and pressure parts read
  double x[3];    // position wrapped into the box (first D used)
  double hinv;    // 1 / h
  double g;       // sigma h^-(D+1) / (Omega rho^2): dW/dr(h) / (Omega rho^2) = g f'(q)
  double p;       // isotropic part of -T: P + B^2/2
  double m;       // mass
  double alpha_b; // resistivity strength of this particle
  // line 2: velocity, signal speed, field, density
  double v[3];
  double cf;      // fast speed sqrt(c^2 + B^2/rho)
  double B[3];    // magnetic field (not B/rho)
  double rho;     // density
};
static_assert(sizeof(ParticleData) == 128);

// r = sqrt(r2) and rinv = 1/r (0 for r2 = 0: coincident particles, grad W(0) = 0) for n
// values, two at a time with SSE2 where available (the same IEEE results as the scalar
// std::sqrt and division, which GCC does not vectorise without -fno-math-errno).
inline void sqrt_and_inverse(const double* r2, double* r, double* rinv, std::size_t n) {
  std::size_t j = 0;
#if defined(__SSE2__)
  const __m128d one = _mm_set1_pd(1.0), zero = _mm_setzero_pd();
  for (; j + 2 <= n; j += 2) {
    const __m128d x = _mm_loadu_pd(r2 + j);
    const __m128d root = _mm_sqrt_pd(x);
    _mm_storeu_pd(r + j, root);
    _mm_storeu_pd(rinv + j, _mm_and_pd(_mm_cmpgt_pd(x, zero), _mm_div_pd(one, root)));
  }
#endif
  for (; j < n; ++j) {
    r[j] = std::sqrt(r2[j]);
    rinv[j] = r2[j] > 0.0 ? 1.0 / r[j] : 0.0;
  }
}

// One thread's buffers for the force loop's compaction pass (index, dx, r^2, r, 1/r of the
// pairs inside the support), sized to the longest neighbour list at each list build. The
// columns start on 64-byte boundaries, so every thread's scratch has the same alignment
// and a vectorised loop over it splits its work (peel, vector body, tail) the same way
// on every thread: same bits for any thread count.
struct PairScratch {
  // dx[0..2], r2, r, rinv of the kept pairs, then the neighbour data the pair physics reads,
  // gathered from the 128-byte records into columns (structure of arrays).
  enum Column : int { dx0, dx1, dx2, r2, r, rinv, hinv, m, mg, p, cf, v0, v1, v2, B0, B1, B2, rho, alpha_b, kColumns };
  std::vector<std::uint32_t> index;
  std::vector<double> buf;
  std::size_t stride = 0;  // doubles per column: a multiple of 8, with 8 to spare
  double* base = nullptr;  // 64-byte aligned start of column 0 inside buf

  std::size_t capacity() const { return stride >= 8 ? stride - 8 : 0; }
  // Room for n pairs, plus 8 past the end that the vector passes may write (vcompress
  // stores a whole vector, blocks of 8 run past a count that is not a multiple of 8).
  void resize(std::size_t n) {
    stride = (n + 7) / 8 * 8 + 8;
    index.assign(stride, 0);
    buf.assign(kColumns * stride + 8, 0.0);
    const auto addr = reinterpret_cast<std::uintptr_t>(buf.data());
    base = buf.data() + ((64 - addr % 64) % 64) / sizeof(double);
  }
  double* column(int k) { return base + static_cast<std::size_t>(k) * stride; }
};

#if SPMODE_HAVE_AVX512_PATH
using simd::cpu_has_avx512;
using simd::lanes_left;

// x_a - x_b at the minimum image for 8 listed neighbours (their record offsets `off`,
// lanes `live`), each component into dx[d], and returns r^2 (the operations of
// separation(); GCC contracts the r^2 sum into FMAs here).
template <int D>
SPMODE_TARGET_V4 inline __m512d min_image_avx512(const double* base, __m256i off, __mmask8 live,
                                                 const double* xa, const double* period,
                                                 const double* half, __m512d* dx) {
  const __m512d zero = _mm512_setzero_pd();
  __m512d r2 = zero;
  for (int d = 0; d < D; ++d) {
    const __m512d xb = _mm512_mask_i32gather_pd(zero, live, off, base + d, 8);
    const __m512d p = _mm512_set1_pd(period[d]);
    __m512d delta = _mm512_sub_pd(_mm512_set1_pd(xa[d]), xb);
    delta = _mm512_mask_sub_pd(delta, _mm512_cmp_pd_mask(delta, _mm512_set1_pd(half[d]), _CMP_GT_OQ), delta, p);
    delta = _mm512_mask_add_pd(delta, _mm512_cmp_pd_mask(delta, _mm512_set1_pd(-half[d]), _CMP_LT_OQ), delta, p);
    dx[d] = delta;
    r2 = _mm512_add_pd(r2, _mm512_mul_pd(delta, delta));
  }
  return r2;
}

// The force loop's compaction pass, 8 listed neighbours at a time: gathers of x_b and
// 1/h_b from the records, dx at its minimum image and r^2 (the operations of
// separation(), though GCC contracts the r^2 sum into FMAs here), then the kept ones
// (r^2 min(1/h)^2 < keep2) packed with vcompress. Writes up to 8 entries past the
// returned count (the scratch is padded).
template <int D>
SPMODE_TARGET_V4 std::size_t compact_avx512(const ParticleData* pd, const std::uint32_t* nb, std::size_t n,
                                            const double* xa, double hinv_a, const double* period,
                                            const double* half, double keep2, std::uint32_t* kept,
                                            double* const* kdx, double* kr2) {
  static_assert(sizeof(ParticleData) == 16 * sizeof(double));
  const double* const base = reinterpret_cast<const double*>(pd);
  const __m512d zero = _mm512_setzero_pd();
  const __m512d ha = _mm512_set1_pd(hinv_a), k2 = _mm512_set1_pd(keep2);
  std::size_t count = 0;
  for (std::size_t j = 0; j < n; j += 8) {
    const __mmask8 live = lanes_left(n - j);
    const __m256i idx = _mm256_maskz_loadu_epi32(live, nb + j);
    const __m256i off = _mm256_slli_epi32(idx, 4);  // 16 doubles per record
    __m512d dx[3] = {zero, zero, zero};
    const __m512d r2 = min_image_avx512<D>(base, off, live, xa, period, half, dx);
    const __m512d hb = _mm512_mask_i32gather_pd(zero, live, off, base + offsetof(ParticleData, hinv) / 8, 8);
    const __m512d hmin = _mm512_maskz_min_pd(0xFF, ha, hb);
    const __mmask8 keep =
        _mm512_mask_cmp_pd_mask(live, _mm512_mul_pd(r2, _mm512_mul_pd(hmin, hmin)), k2, _CMP_LT_OQ);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(kept + count), _mm256_maskz_compress_epi32(keep, idx));
    for (int d = 0; d < D; ++d) _mm512_storeu_pd(kdx[d] + count, _mm512_maskz_compress_pd(keep, dx[d]));
    _mm512_storeu_pd(kr2 + count, _mm512_maskz_compress_pd(keep, r2));
    count += static_cast<std::size_t>(__builtin_popcount(keep));
  }
  return count;
}

// 1/sqrt(x) for x > 0 (0 for x = 0) to about one ulp: the 14-bit vrsqrt14pd estimate and
// two Newton steps y <- y (3/2 - x/2 y^2) (relative error 2^-14 -> 2^-27 -> 2^-54, plus
// the rounding of the steps). Several times cheaper than vsqrtpd + vdivpd, which were a
// third of the AVX-512 force function's time; it rounds differently from sqrt and 1/r
// (round-off only).
SPMODE_TARGET_V4 inline __m512d rsqrt_avx512(__m512d x) {
  const __m512d half_x = _mm512_mul_pd(_mm512_set1_pd(0.5), x), three_halves = _mm512_set1_pd(1.5);
  const __mmask8 positive = _mm512_cmp_pd_mask(x, _mm512_setzero_pd(), _CMP_GT_OQ);
  __m512d y = _mm512_maskz_rsqrt14_pd(positive, x);
  y = _mm512_mul_pd(y, _mm512_fnmadd_pd(half_x, _mm512_mul_pd(y, y), three_halves));
  y = _mm512_mul_pd(y, _mm512_fnmadd_pd(half_x, _mm512_mul_pd(y, y), three_halves));
  return _mm512_maskz_mov_pd(positive, y);
}

// The density passes' inputs, 8 listed neighbours at a time: r = |x_a - x_b| at the
// minimum image (as sqrt(separation()), the r^2 sum FMA-contracted) and m_b, into columns.
// (rsqrt_avx512 here instead of vsqrtpd measured no gain: kept exact.)
template <int D>
SPMODE_TARGET_V4 void distances_avx512(const ParticleData* pd, const std::uint32_t* nb, std::size_t n,
                                       const double* xa, const double* period, const double* half,
                                       double* r, double* m) {
  const double* const base = reinterpret_cast<const double*>(pd);
  const __m512d zero = _mm512_setzero_pd();
  for (std::size_t j = 0; j < n; j += 8) {
    const __mmask8 live = lanes_left(n - j);
    const __m256i off = _mm256_slli_epi32(_mm256_maskz_loadu_epi32(live, nb + j), 4);
    __m512d dx[3];
    const __m512d r2 = min_image_avx512<D>(base, off, live, xa, period, half, dx);
    _mm512_store_pd(r + j, _mm512_maskz_sqrt_pd(0xFF, r2));
    _mm512_store_pd(m + j, _mm512_mask_i32gather_pd(zero, live, off, base + offsetof(ParticleData, m) / 8, 8));
  }
}

// r = |r_ab| and 1/r (0 for r2 = 0) for the kept pairs, 8 at a time: 1/r by rsqrt_avx512,
// r = r^2 (1/r). Columns 64-byte aligned and padded.
SPMODE_TARGET_V4 inline void sqrt_and_inverse_avx512(const double* r2, double* r, double* rinv, std::size_t n) {
  for (std::size_t j = 0; j < n; j += 8) {
    const __m512d x = _mm512_load_pd(r2 + j);
    const __m512d inv = rsqrt_avx512(x);
    _mm512_store_pd(r + j, _mm512_mul_pd(x, inv));
    _mm512_store_pd(rinv + j, inv);
  }
}

// The neighbour data of the kept pairs into columns, 8 records at a time by gathers.
template <bool Mag, bool Diss>
SPMODE_TARGET_V4 void gather_avx512(const ParticleData* pd, const std::uint32_t* kept, std::size_t n,
                                    double* const* col) {
  const double* const base = reinterpret_cast<const double*>(pd);
  const __m512d zero = _mm512_setzero_pd();
  constexpr int kHinv = offsetof(ParticleData, hinv) / 8, kG = offsetof(ParticleData, g) / 8,
                kP = offsetof(ParticleData, p) / 8, kM = offsetof(ParticleData, m) / 8,
                kAlpha = offsetof(ParticleData, alpha_b) / 8, kV = offsetof(ParticleData, v) / 8,
                kCf = offsetof(ParticleData, cf) / 8, kB = offsetof(ParticleData, B) / 8,
                kRho = offsetof(ParticleData, rho) / 8;
  for (std::size_t j = 0; j < n; j += 8) {
    const __mmask8 live = lanes_left(n - j);
    const __m256i off = _mm256_slli_epi32(_mm256_maskz_loadu_epi32(live, kept + j), 4);
    auto g = [&](int field) { return _mm512_mask_i32gather_pd(zero, live, off, base + field, 8); };
    using C = PairScratch::Column;
    const __m512d m = g(kM);
    _mm512_store_pd(col[C::hinv] + j, g(kHinv));
    _mm512_store_pd(col[C::m] + j, m);
    _mm512_store_pd(col[C::mg] + j, _mm512_mul_pd(m, g(kG)));
    _mm512_store_pd(col[C::p] + j, g(kP));
    _mm512_store_pd(col[C::cf] + j, g(kCf));
    _mm512_store_pd(col[C::v0] + j, g(kV));
    _mm512_store_pd(col[C::v1] + j, g(kV + 1));
    _mm512_store_pd(col[C::v2] + j, g(kV + 2));
    if constexpr (Mag) {
      _mm512_store_pd(col[C::B0] + j, g(kB));
      _mm512_store_pd(col[C::B1] + j, g(kB + 1));
      _mm512_store_pd(col[C::B2] + j, g(kB + 2));
    }
    if constexpr (Diss) {
      _mm512_store_pd(col[C::rho] + j, g(kRho));
      _mm512_store_pd(col[C::alpha_b] + j, g(kAlpha));
    }
  }
}
#endif

template <KernelKind K, int D>
class Spm final : public SpmRhs {
  using Kern = Kernel<K, D>;
  static constexpr double kSupport = Kern::support;

 public:
  Spm(const SchemeSetup& setup, const SpmOptions& options)
      : physics_(setup.physics),
        box_(box_of<D>(setup)),
        masses_(setup.masses),
        skin_(setup.skin_fraction * kSupport * mean_h0(setup)),
        list_(box_, kSupport, skin_),
        brute_(options.brute_force_neighbours) {
    // The sums over a list do not need it sorted (neighbours.hpp, ListOrder).
    list_.set_order(ListOrder::as_found);
    layout_ = layout_for(setup);
    n_ = layout_.n;
#if SPMODE_HAVE_AVX512_PATH
    // The gathers address records by 32-bit offsets index * 16 doubles: n < 2^27.
    wide_ = !options.portable_force_loop && cpu_has_avx512() && n_ < (std::size_t{1} << 27);
#endif
    for (int d = 0; d < D; ++d) {
      length_[d] = box_.length(d);
      half_length_[d] = 0.5 * box_.length(d);
      periodic_[d] = box_.periodic[d];
      min_image_.period[d] = periodic_[d] ? length_[d] : 0.0;
      min_image_.half[d] = periodic_[d] ? half_length_[d] : std::numeric_limits<double>::infinity();
    }
    const double h_max = *std::max_element(setup.h0.begin(), setup.h0.end());
    for (int d = 0; d < D; ++d)
      if (periodic_[d] && !(length_[d] > 2.0 * (kSupport * h_max + skin_)))
        throw std::invalid_argument(
            "SPM: periodic box length " + std::to_string(length_[d]) + " in dimension " +
            std::to_string(d) + " must exceed 2 (support * max h0 + skin) = " +
            std::to_string(2.0 * (kSupport * h_max + skin_)) + " (h0 too large for the box)");
    pd_.resize(n_);
    status_.assign(n_, 0);
    xi_.assign(n_, 0.0);
    fields_.rho.assign(n_, 0.0);
    fields_.h = setup.h0;
    fields_.omega.assign(n_, 1.0);
    fields_.pressure.assign(n_, 0.0);
    fields_.divb.assign(n_, 0.0);
    fields_.divb_err.assign(n_, 0.0);
    fields_.vsig.assign(n_, 0.0);
    if (!physics_.fixed_h) h_built_ = setup.h0;  // fixed h: h is always h0, nothing to track
    hfact_pow_d_ = std::pow(physics_.hfact, D);
  }

  const StateLayout& layout() const override { return layout_; }
  double courant_dt() const override { return courant_dt_; }
  const std::string& last_error() const override { return error_; }
  const ParticleFields& fields() const override { return fields_; }
  std::span<const double> masses() const override { return masses_; }
  const SpmCounters& counters() const override { return counters_; }
  NeighbourWork neighbour_work() const override {
    return brute_ ? NeighbourWork{brute_builds_, 0.0} : NeighbourWork{list_.rebuild_count(), list_.total_build_seconds()};
  }

  Rebuild rebuild_neighbours(const double* y) override {
    const std::span<const double> x(y, n_ * D);
    const auto t0 = std::chrono::steady_clock::now();
    Rebuild r;
    rebuild_lists(x);
    if (!brute_) r.binning_seconds = list_.last_timings().tree_seconds;
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

  int evaluate(double /*t*/, const double* y, double* ydot) override {
    error_.clear();
    try {
      return evaluate_impl(y, ydot);
    } catch (const std::exception& e) {  // e.g. the neighbour list refuses an h too large
      error_ = std::string("SPM: ") + e.what();
      return 1;
    }
  }

 private:
  // ---- per-pair geometry ---------------------------------------------------------
  // Periods of the box (0 in open dimensions) and half-periods (infinity there). The pair
  // loops copy it into a local first, so the compiler sees plain values it may select
  // between (a member read inside the conditional would be a conditional load).
  struct MinImage {
    double period[D], half[D];
  };
  // dx = x_a - x_b at its minimum image (both wrapped, so one shift suffices); returns r^2.
  // Branch-free: open dimensions have period 0 and half-period infinity.
  static double separation(const MinImage& mi, const double* xa, const double* xb, double* dx) {
    double r2 = 0.0;
    for (int d = 0; d < D; ++d) {
      double delta = xa[d] - xb[d];
      delta -= delta > mi.half[d] ? mi.period[d] : 0.0;
      delta += delta < -mi.half[d] ? mi.period[d] : 0.0;
      dx[d] = delta;
      r2 += delta * delta;
    }
    return r2;
  }
  // sigma h^-(D+1) = sigma hinv^(D+1)
  static double dw_norm(double hinv) { return Kern::sigma * detail::ipow<D>(hinv) * hinv; }

  std::span<const std::uint32_t> neighbours(std::size_t a) const {
    if (brute_) return {brute_lists_[a].data(), brute_lists_[a].size()};
    return list_.of(a);
  }

  std::string where(std::size_t a) const {
    std::ostringstream os;
    os.precision(10);
    os << "particle " << a << " at x = (";
    for (int d = 0; d < D; ++d) os << (d ? ", " : "") << pd_[a].x[d];
    os << "), h = " << fields_.h[a];
    return os.str();
  }

  // ---- the evaluation ------------------------------------------------------------
  int evaluate_impl(const double* y, double* ydot) {
    const std::span<const double> x(y, n_ * D);
    if (int rc = load_particles(y); rc != 0) return rc;

    // Neighbour list for the current positions and the current (or last) h.
    if (brute_) {
      build_brute(x);
    } else if (list_.update(x, fields_.h) && !physics_.fixed_h) {
      h_built_ = fields_.h;
    }
    counters_.h_rebuild_redos = 0;
    counters_.density_passes = 0;
    update_parallel();

    if (physics_.fixed_h) {
      density_fixed_h();
    } else {
      if (int rc = density_variable_h(x); rc != 0) return rc;
    }
    if (int rc = particle_state(y); rc != 0) return rc;

    size_scratch();
    const bool magnetic = any_field_;
    const bool correction = magnetic && any_xi_;
    const bool dissipation = physics_.viscosity || (physics_.resistivity && magnetic);
    if (magnetic && physics_.resistivity && physics_.resistivity_switch) resistivity_switch();

    if (magnetic) {
      if (correction) {
        if (dissipation) force<true, true, true>(ydot);
        else force<true, true, false>(ydot);
      } else {
        if (dissipation) force<true, false, true>(ydot);
        else force<true, false, false>(ydot);
      }
    } else {
      if (dissipation) force<false, false, true>(ydot);
      else force<false, false, false>(ydot);
    }
    counters_.listed_pairs = 0;
    if (brute_) {
      for (const auto& l : brute_lists_) counters_.listed_pairs += l.size();
    } else {
      counters_.listed_pairs = list_.total_pairs();
    }
    counters_.neighbour_builds = brute_ ? brute_builds_ : list_.rebuild_count();
    return 0;
  }

  // Scratch for the force loop: one per thread, as long as the longest list. Resized only
  // after a list build (or a change of the thread count), so evaluate() does not allocate.
  void size_scratch() {
    const std::size_t builds = brute_ ? brute_builds_ : list_.rebuild_count();
    const std::size_t threads = static_cast<std::size_t>(std::max(1, omp_get_max_threads()));
    if (builds == scratch_builds_ && scratch_.size() >= threads) return;
    std::size_t longest = 0;
    for (std::size_t a = 0; a < n_; ++a) longest = std::max(longest, neighbours(a).size());
    if (scratch_.size() < threads) scratch_.resize(threads);
    for (PairScratch& s : scratch_)
      if (s.capacity() < longest || s.base == nullptr) s.resize(longest);
    scratch_builds_ = builds;
  }

  // Threads only where there is work (parallel_threshold.hpp).
  void update_parallel() {
    parallel_ = detail::enough_work_for_threads(n_, brute_, brute_lists_, list_);
    counters_.threaded = parallel_;
  }

  void build_brute(std::span<const double> x) {
    brute_lists_ = brute_force_neighbours<D>(box_, x, fields_.h, kSupport, skin_);
    if (!physics_.fixed_h) h_built_ = fields_.h;
    ++brute_builds_;
  }

  // The lists rebuilt now, at x and the current h, whatever the skin says.
  void rebuild_lists(std::span<const double> x) {
    if (brute_) {
      build_brute(x);
    } else {
      list_.build(x, fields_.h);
      if (!physics_.fixed_h) h_built_ = fields_.h;
    }
  }

  // Wrapped positions, masses, velocities and h into pd_; rejects non-finite input.
  int load_particles(const double* y) {
    const double* x = y;
    const double* v = y + layout_.offset(Block::velocity);
    std::size_t first_bad = n_;
#pragma omp parallel for schedule(static) reduction(min : first_bad) if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      ParticleData& P = pd_[a];
      bool ok = true;
      for (int d = 0; d < 3; ++d) P.x[d] = 0.0;
      for (int d = 0; d < D; ++d) {
        const double xd = x[a * D + d];
        ok = ok && std::isfinite(xd);
        P.x[d] = box_.wrap(xd, d);
      }
      for (int k = 0; k < 3; ++k) {
        P.v[k] = v[a * 3 + k];
        ok = ok && std::isfinite(P.v[k]);
      }
      P.m = masses_[a];
      if (!ok) first_bad = std::min(first_bad, a);
    }
    if (first_bad < n_) {
      error_ = "SPM: non-finite position or velocity of particle " + std::to_string(first_bad);
      return 1;
    }
    return 0;
  }

  // rho_a = sum_b m_b W(r_ab, h_a), self term included; h fixed, Omega = 1.
  // Branch-free over the listed neighbours: f(q) = 0 beyond the support.
  void density_fixed_h() {
    size_scratch();
#pragma omp parallel for schedule(static) if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      const double hinv = 1.0 / fields_.h[a];
#if SPMODE_HAVE_AVX512_PATH
      const double sum = use_wide(a) ? density_sum_avx512(a, hinv) : density_sum(a, hinv);
#else
      const double sum = density_sum(a, hinv);
#endif
      const double rho = Kern::sigma * detail::ipow<D>(hinv) * sum;  // W = sigma h^-D f(q)
      fields_.rho[a] = rho;
      fields_.omega[a] = 1.0;
    }
    counters_.density_passes = n_;
  }

  // sum_b m_b f(r_ab / h_a), self term included (portable: an SSE2 simd loop).
  double density_sum(std::size_t a, double hinv) const {
    const ParticleData* const pd = pd_.data();
    const ParticleData& A = pd[a];
    const MinImage mi = min_image_;
    double sum = A.m * Kern::f(0.0);
    const std::span<const std::uint32_t> nb = neighbours(a);
    const std::size_t count = nb.size();
    const std::uint32_t* idx = nb.data();
#pragma omp simd reduction(+ : sum)
    for (std::size_t j = 0; j < count; ++j) {
      const ParticleData& B = pd[idx[j]];
      double dx[D];
      const double r2 = separation(mi, A.x, B.x, dx);
      sum += B.m * Kern::f(std::sqrt(r2) * hinv);
    }
    return sum;
  }
#if SPMODE_HAVE_AVX512_PATH
  // The same sum on the AVX-512 path: r and m_b of all listed neighbours into this
  // thread's scratch by gathers, then an 8-wide simd sum of the kernel.
  SPMODE_TARGET_V4 double density_sum_avx512(std::size_t a, double hinv) {
    PairScratch& S = scratch_[omp_get_thread_num()];
    const std::size_t count = neighbours(a).size();
    double* const r = S.column(PairScratch::r);
    double* const m = S.column(PairScratch::m);
    distances_wide(a, r, m);
    double sum = pd_[a].m * Kern::f(0.0);
#pragma omp simd reduction(+ : sum)
    for (std::size_t j = 0; j < count; ++j) sum += m[j] * Kern::f(r[j] * hinv);
    return sum;
  }
#endif

  // Variable h: solve rho_a = sum_b m_b W(r_ab, h_a) and h_a = hfact (m_a/rho_a)^(1/D)
  // jointly, per particle, by Newton on f(h) = rho_sum(h) - m hfact^D / h^D with a
  // bracket [lo, hi] kept from the signs of f (bisection when Newton leaves it).
  // Omega_a = 1 + h_a/(D rho_a) sum_b m_b dW/dh (METHOD.md §2).
  // Returns 0, or 1 (recoverable) naming the first particle that failed.
  int solve_h_pass() {
    const int max_it = physics_.h_max_iterations;
    const double tol = physics_.h_tolerance;
    double h_limit = std::numeric_limits<double>::infinity();  // min-image validity
    for (int d = 0; d < D; ++d)
      if (periodic_[d])  // the list needs L > 2 (support h + skin); keep clear of round-off
        h_limit = std::min(h_limit, (1.0 - 1e-9) * (half_length_[d] - skin_) / kSupport);
    std::size_t first_bad = n_, passes = 0;
    int any_short = 0;
    size_scratch();  // after a list rebuild: room for the longest list
#pragma omp parallel for schedule(static) reduction(min : first_bad) reduction(+ : passes) \
    reduction(| : any_short) if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      const ParticleData& A = pd_[a];
      // r_ab and m_b of the listed neighbours, once: only h changes between iterations.
      PairScratch& S = scratch_[omp_get_thread_num()];
      double* const r_of = S.column(PairScratch::r);
      double* const m_of = S.column(PairScratch::m);
      const std::size_t count = neighbours(a).size();
#if SPMODE_HAVE_AVX512_PATH
      const bool wide = use_wide(a);
      if (wide) distances_wide(a, r_of, m_of);
      else distances(a, r_of, m_of);
#else
      distances(a, r_of, m_of);
#endif
      const double m_eta = A.m * hfact_pow_d_;
      double h = fields_.h[a], lo = 0.0, hi = std::numeric_limits<double>::infinity();
      // The list covers this particle's neighbours up to about h_built + skin/support; past
      // that the sums would miss particles, so stop and ask for a wider list (status 4).
      const double h_cover = h_built_[a] + skin_ / kSupport;
      int status = 1;  // 1: no convergence, 2: Omega <= 0, 3: h beyond the box limit, 4: list too short
      int it = 0;
      double rho = 0.0, dsum = 0.0;
      bool polished = false;
      for (it = 1; it <= max_it || polished; ++it) {  // a polish sum may be the (max_it+1)-th
        // rho = sigma h^-D sum m f(q),  sum m dW/dh = -sigma h^-(D+1) sum m [D f + q f']
        const double hinv = 1.0 / h;
        double sum_f = A.m * Kern::f(0.0), sum_g = A.m * D * Kern::f(0.0);
#if SPMODE_HAVE_AVX512_PATH
        if (wide) h_sums_avx512(r_of, m_of, count, hinv, sum_f, sum_g);
        else h_sums(r_of, m_of, count, hinv, sum_f, sum_g);
#else
        h_sums(r_of, m_of, count, hinv, sum_f, sum_g);
#endif
        const double norm = Kern::sigma * detail::ipow<D>(hinv);
        rho = norm * sum_f;
        dsum = -norm * hinv * sum_g;
        const double rho_target = m_eta * detail::ipow<D>(1.0 / h);
        const double f = rho - rho_target;
        const double fprime = dsum + D * rho_target / h;
        if (polished) { status = 0; break; }
        if (f < 0.0) lo = h; else hi = h;
        const double step = -f / fprime;
        if (fprime > 0.0 && std::abs(step) <= tol * h) {
          // Converged. Unless the step is at round-off already, take it and sum once more:
          // the h error drops from ~tol to ~tol^2, so h (and f) is smooth in the state and
          // identical configurations get identical h whatever their iteration history.
          if (std::abs(step) <= 4.0 * std::numeric_limits<double>::epsilon() * h) { status = 0; break; }
          h += step;
          polished = true;
          continue;
        }
        double h_new = h + step;
        if (!(fprime > 0.0 && h_new > lo && h_new < hi))  // leave Newton: bisect or expand
          h_new = std::isinf(hi) ? 2.0 * h : 0.5 * (lo + hi);
        if (hi - lo <= tol * h) { status = 0; break; }  // bracket collapsed (non-smooth kernel)
        h = h_new;
        if (!(h < h_limit)) { status = 3; break; }
        if (h > h_cover) { status = 4; break; }
      }
      passes += static_cast<std::size_t>(std::min(it, max_it + 1));
      if (status == 0) {
        const double omega = 1.0 + h / (D * rho) * dsum;
        if (!(omega > 0.0 && std::isfinite(omega))) status = 2;
        fields_.omega[a] = omega;
      }
      fields_.h[a] = h;
      fields_.rho[a] = rho;
      status_[a] = status;
      if (status == 4) any_short = 1;
      else if (status != 0) first_bad = std::min(first_bad, a);
    }
    counters_.density_passes += passes;
    if (first_bad < n_) {
      const std::size_t a = first_bad;
      const char* why = status_[a] == 1 ? "did not converge in h_max_iterations"
                        : status_[a] == 2 ? "gave Omega <= 0 (grad-h term)"
                                          : "needs support*h + skin beyond half the periodic box";
      error_ = "SPM variable h: " + where(a) + ", rho = " + std::to_string(fields_.rho[a]) +
               ": the h-rho iteration " + why;
      return 1;
    }
    return any_short ? 2 : 0;
  }

  // r_ab = |x_a - x_b| (minimum image) and m_b of a's listed neighbours into r, m.
  void distances(std::size_t a, double* r, double* m) const {
    const ParticleData& A = pd_[a];
    const MinImage mi = min_image_;
    std::size_t j = 0;
    for (std::uint32_t b : neighbours(a)) {
      const ParticleData& B = pd_[b];
      double dx[D];
      r[j] = std::sqrt(separation(mi, A.x, B.x, dx));
      m[j] = B.m;
      ++j;
    }
  }
  // The h iteration's sums (portable: in list order, one at a time):
  // sum_f += m f(q), sum_g += m [D f(q) + q f'(q)], q = r / h.
  static void h_sums(const double* r, const double* m, std::size_t n, double hinv, double& sum_f,
                     double& sum_g) {
    for (std::size_t j = 0; j < n; ++j) {
      const double q = r[j] * hinv;
      const double fq = Kern::f(q);
      sum_f += m[j] * fq;
      sum_g += m[j] * (D * fq + q * Kern::df(q));
    }
  }
#if SPMODE_HAVE_AVX512_PATH
  SPMODE_TARGET_V4 void distances_wide(std::size_t a, double* r, double* m) const {
    const std::span<const std::uint32_t> nb = neighbours(a);
    distances_avx512<D>(pd_.data(), nb.data(), nb.size(), pd_[a].x, min_image_.period, min_image_.half, r, m);
  }
  SPMODE_TARGET_V4 static void h_sums_avx512(const double* r, const double* m, std::size_t n, double hinv,
                                             double& sum_f, double& sum_g) {
    double sf = sum_f, sg = sum_g;
#pragma omp simd reduction(+ : sf, sg)
    for (std::size_t j = 0; j < n; ++j) {
      const double q = r[j] * hinv;
      const double fq = Kern::f(q);
      sf += m[j] * fq;
      sg += m[j] * (D * fq + q * Kern::df(q));
    }
    sum_f = sf;
    sum_g = sg;
  }
#endif

  bool list_is_stale(std::span<const double> x) const {
    if (!brute_) return list_.needs_rebuild(x, fields_.h);
    double dh = 0.0;  // brute force: built at these very positions, only h matters
    for (std::size_t a = 0; a < n_; ++a) dh = std::max(dh, fields_.h[a] - h_built_[a]);
    return kSupport * dh > skin_;
  }

  int density_variable_h(std::span<const double> x) {
    constexpr int kMaxRedo = 12;
    for (int redo = 0;; ++redo) {
      const int rc = solve_h_pass();
      if (rc == 1) return rc;
      // Did some h grow past what the list covers (skin rule (S) of neighbours.hpp)?
      if (rc == 0 && !list_is_stale(x)) return 0;
      if (redo == kMaxRedo) {
        std::size_t a = 0;
        while (a + 1 < n_ && status_[a] != 4) ++a;
        error_ = "SPM variable h: " + where(a) + ": h keeps growing, neighbour list still too short after " +
                 std::to_string(kMaxRedo) + " rebuilds";
        return 1;
      }
      rebuild_lists(x);  // (variable h: h_built_ follows)
      ++counters_.h_rebuild_redos;
    }
  }

  // Per-particle P, B, sound and fast speeds, xi; flags for the force loop.
  int particle_state(const double* y) {
    const double* bstate = y + layout_.offset(Block::magnetic);
    const double* u = layout_.has_energy ? y + layout_.offset(Block::energy) : nullptr;
    const bool b_over_rho = physics_.induction == Induction::b_over_rho;
    const bool adiabatic = physics_.eos == EosKind::adiabatic;
    const double cs2 = physics_.cs * physics_.cs, gamma = physics_.gamma;
    const double alpha_b = physics_.alpha_resist;
    int any_field = 0, any_xi = 0;
    std::size_t first_bad = n_;
#pragma omp parallel for schedule(static) reduction(| : any_field, any_xi) reduction(min : first_bad) \
    if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      ParticleData& P = pd_[a];
      const double rho = fields_.rho[a];
      P.hinv = 1.0 / fields_.h[a];
      P.rho = rho;
      P.g = dw_norm(P.hinv) / (fields_.omega[a] * rho * rho);
      double pressure, c2;
      if (adiabatic) {
        pressure = (gamma - 1.0) * rho * u[a];       // P = (gamma - 1) rho u
        c2 = gamma * (gamma - 1.0) * u[a];           // c^2 = gamma P / rho
        if (!(u[a] >= 0.0)) first_bad = std::min(first_bad, a);
      } else {
        pressure = cs2 * rho;                        // P = c_s^2 rho
        c2 = cs2;
      }
      const double scale = b_over_rho ? rho : 1.0;  // B = rho (B/rho) or B itself
      double b2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        P.B[k] = scale * bstate[a * 3 + k];
        b2 += P.B[k] * P.B[k];
      }
      if (!std::isfinite(b2)) first_bad = std::min(first_bad, a);
      if (b2 > 0.0) any_field |= 1;
      P.p = pressure + 0.5 * b2;
      P.cf = std::sqrt(c2 + b2 / rho);
      P.alpha_b = alpha_b;
      xi_[a] = xi_for(physics_, pressure, b2);
      if (xi_[a] != 0.0) any_xi |= 1;
      fields_.pressure[a] = pressure;
    }
    if (first_bad < n_) {
      error_ = "SPM: " + where(first_bad) +
               (adiabatic && !(u[first_bad] >= 0.0)
                    ? " has negative or non-finite internal energy u = " + std::to_string(u[first_bad])
                    : std::string(" has a non-finite magnetic field"));
      return 1;
    }
    any_field_ = any_field != 0;
    any_xi_ = any_xi != 0;
    return 0;
  }

  // Tricco & Price (2013) switch: alpha_B,a = min(h_a |grad B|_a / |B_a|, alpha_resist),
  // |grad B| the Frobenius norm of (grad B)_a = -1/(Omega_a rho_a) sum_b m_b (B_a - B_b) (x) grad_a W_ab(h_a).
  void resistivity_switch() {
    const double alpha_max = physics_.alpha_resist;
#pragma omp parallel for schedule(static) if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      const ParticleData& A = pd_[a];
      const MinImage mi = min_image_;
      const double h = fields_.h[a], r2max = sq(kSupport * h);
      double g[D][3] = {};
      for (std::uint32_t b : neighbours(a)) {
        const ParticleData& B = pd_[b];
        double dx[D];
        const double r2 = separation(mi, A.x, B.x, dx);
        if (!(r2 < r2max) || r2 == 0.0) continue;
        const double r = std::sqrt(r2);
        const double w = B.m * Kern::dWdr(r, h) / r;
        for (int i = 0; i < D; ++i)
          for (int k = 0; k < 3; ++k) g[i][k] += (A.B[k] - B.B[k]) * dx[i] * w;
      }
      double norm2 = 0.0, b2 = 0.0;
      for (int i = 0; i < D; ++i)
        for (int k = 0; k < 3; ++k) norm2 += g[i][k] * g[i][k];
      for (int k = 0; k < 3; ++k) b2 += A.B[k] * A.B[k];
      const double grad = std::sqrt(norm2) / (fields_.omega[a] * A.rho);  // 1/(Omega rho)
      pd_[a].alpha_b = b2 > 0.0 ? std::min(alpha_max, h * grad / std::sqrt(b2)) : alpha_max;
    }
  }

  // Loop-invariant inputs of the force loop, set once per evaluation.
  struct ForceSetup {
    double* xdot;
    double* vdot;
    double* bdot;
    double* udot;  // nullptr without an energy equation
    bool b_form;
    double alpha_v, beta_v;
    double visc_on;    // the 1/2 of q = (1/2) rho v_sig w, or 0 (viscosity off)
    double resist_on;  // 1 or 0
  };
  // What one particle adds to the loop's reductions.
  struct ForceResult {
    double dt;          // h_a / v_sig,a (infinity for v_sig = 0)
    std::size_t pairs;  // pairs inside support max(h_a, h_b)
  };

  // The force loop (METHOD.md §2), gather form: particle a sums over its own neighbours
  // and writes only its own derivatives. Template flags: Mag (any B != 0), Corr (any
  // xi_a != 0), Diss (viscosity, or resistivity with B).
  template <bool Mag, bool Corr, bool Diss>
  void force(double* ydot) {
    ForceSetup c;
    c.xdot = ydot;
    c.vdot = ydot + layout_.offset(Block::velocity);
    c.bdot = ydot + layout_.offset(Block::magnetic);
    c.udot = layout_.has_energy ? ydot + layout_.offset(Block::energy) : nullptr;
    c.b_form = physics_.induction == Induction::b;
    c.alpha_v = physics_.alpha_visc;
    c.beta_v = physics_.beta_visc;
    c.visc_on = physics_.viscosity ? 0.5 : 0.0;
    c.resist_on = physics_.resistivity ? 1.0 : 0.0;
    double min_dt = std::numeric_limits<double>::infinity();
    std::size_t pairs = 0;
#pragma omp parallel if (parallel_)
    {
      PairScratch& S = scratch_[omp_get_thread_num()];
#pragma omp for schedule(static) reduction(min : min_dt) reduction(+ : pairs)
      for (std::size_t a = 0; a < n_; ++a) {
#if SPMODE_HAVE_AVX512_PATH
        const ForceResult r = use_wide(a) ? force_particle_avx512<Mag, Corr, Diss>(a, S, c)
                                          : force_particle<Mag, Corr, Diss>(a, S, c);
#else
        const ForceResult r = force_particle<Mag, Corr, Diss>(a, S, c);
#endif
        min_dt = std::min(min_dt, r.dt);
        pairs += r.pairs;
      }
    }  // omp parallel
    courant_dt_ = min_dt;
    counters_.force_pairs = pairs;
  }

  // The forces on one particle a, in two passes. (1) Compaction: the list holds every
  // pair within support max(h_a, h_b) + skin; those beyond support max(h_a, h_b)
  // (1 + 1e-12) have q_a, q_b >= support, where f' is exactly 0, so they would add exact
  // zeros: keep the others (index, dx, r^2) in this thread's scratch (~30% fewer pairs
  // with a 10% skin), then r and 1/r of the kept pairs. (2) The pair physics over the
  // kept pairs, an `omp simd` loop with all sums as reductions. On the AVX-512 path
  // (force_particle_avx512) the compaction is a vector loop (gathers, vcompress), the
  // kept neighbours' data are gathered into aligned columns and GCC vectorises the pair
  // physics 8 wide with FMAs; the portable path (SSE2) reads the records in the loop.
  // Only vsig and the pair count test the exact support.
  template <bool Mag, bool Corr, bool Diss>
  ForceResult force_particle(std::size_t a, PairScratch& S, const ForceSetup& c) {
    return force_body<Mag, Corr, Diss, false>(a, S, c);
  }
#if SPMODE_HAVE_AVX512_PATH
  template <bool Mag, bool Corr, bool Diss>
  SPMODE_TARGET_V4 ForceResult force_particle_avx512(std::size_t a, PairScratch& S, const ForceSetup& c) {
    return force_body<Mag, Corr, Diss, true>(a, S, c);
  }
#endif

  // Wide: the AVX-512 data movement (vector compaction and gathers); the pair physics is
  // the same source either way, vectorised by the compiler for the instruction set of the
  // function it is inlined into.
  template <bool Mag, bool Corr, bool Diss, bool Wide>
  [[gnu::always_inline]] inline ForceResult force_body(std::size_t a, PairScratch& S, const ForceSetup& c) {
    constexpr double support2 = kSupport * kSupport;
    const ParticleData* const pd = pd_.data();
    const ParticleData& A = pd[a];
    const MinImage mi = min_image_;
    const double h_a = fields_.h[a];
    const double s_a = 1.0 / (fields_.omega[a] * A.rho * A.rho);  // 1/(Omega rho^2)
    const double norm_a = dw_norm(A.hinv);                       // dW/dr(h_a) = norm_a f'(q_a)
    std::uint32_t* const kept = S.index.data();
    using C = PairScratch::Column;
    double* const kdx0 = S.column(C::dx0);
    double* const kdx1 = S.column(C::dx1);
    double* const kdx2 = S.column(C::dx2);
    double* const kr2 = S.column(C::r2);
    double* const kr = S.column(C::r);
    double* const krinv = S.column(C::rinv);
    std::size_t count = 0;
    constexpr double keep2 = support2 * (1.0 + 1e-12);
    const std::span<const std::uint32_t> nb = neighbours(a);
#if SPMODE_HAVE_AVX512_PATH
    if constexpr (Wide) {
      double* col[PairScratch::kColumns];
      for (int k = 0; k < PairScratch::kColumns; ++k) col[k] = S.column(k);
      count = compact_avx512<D>(pd, nb.data(), nb.size(), A.x, A.hinv, mi.period, mi.half, keep2, kept, col, kr2);
      sqrt_and_inverse_avx512(kr2, kr, krinv, count);
      gather_avx512<Mag, Diss>(pd, kept, count, col);
    }
#endif
    if constexpr (!Wide) {
      for (std::uint32_t b : nb) {
        const ParticleData& B = pd[b];
        double dx[D];
        const double r2 = separation(mi, A.x, B.x, dx);
        const double hinv_min = std::min(A.hinv, B.hinv);
        kept[count] = b;
        kdx0[count] = dx[0];
        if constexpr (D > 1) kdx1[count] = dx[1];
        if constexpr (D > 2) kdx2[count] = dx[2];
        kr2[count] = r2;
        count += r2 * (hinv_min * hinv_min) < keep2;  // branch-free compaction
      }
      sqrt_and_inverse(kr2, kr, krinv, count);
    }
    // The neighbour data the pair physics reads: columns filled by the gathers (AVX-512),
    // or the records themselves (portable: a copy would cost more than it saves there).
    double* const bhinv = S.column(C::hinv);
    double* const bm = S.column(C::m);
    double* const bmg = S.column(C::mg);
    double* const bp = S.column(C::p);
    double* const bcf = S.column(C::cf);
    double* const bv0 = S.column(C::v0);
    double* const bv1 = S.column(C::v1);
    double* const bv2 = S.column(C::v2);
    double* const bB0 = S.column(C::B0);
    double* const bB1 = S.column(C::B1);
    double* const bB2 = S.column(C::B2);
    double* const brho = S.column(C::rho);
    double* const balpha = S.column(C::alpha_b);
    // Particle a's data as plain locals (the simd loop must read nothing through `this`).
    const double hinv_a = A.hinv, cf_a = A.cf, p_a = A.p, rho_a = A.rho, alpha_a = A.alpha_b;
    const double va0 = A.v[0], va1 = A.v[1], va2 = A.v[2];
    const double Ba0 = A.B[0], Ba1 = A.B[1], Ba2 = A.B[2];
    const double alpha_v = c.alpha_v, beta_v = c.beta_v, visc_on = c.visc_on, resist_on = c.resist_on;
    double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0;  // dv_a/dt without the correction
    double ind0 = 0.0, ind1 = 0.0, ind2 = 0.0;  // sum m_b v_ab (B_a . grad W_a)
    double res0 = 0.0, res1 = 0.0, res2 = 0.0;  // resistive sum m_b K_ab B_ab
    double corr = 0.0;                          // symmetric div B / rho operator
    double div = 0.0;                           // sum m_b (B_a - B_b) . grad W_a
    double vgrad = 0.0;                         // sum m_b v_ab . grad W_a  (= Omega_a drho_a/dt)
    double heat = 0.0;                          // dissipative heating
    double vsig = cf_a;
    std::size_t inside_count = 0;
#pragma omp simd reduction(+ : acc0, acc1, acc2, ind0, ind1, ind2, res0, res1, res2, corr, div, vgrad, \
                               heat, inside_count) reduction(max : vsig)
    for (std::size_t j = 0; j < count; ++j) {
      const ParticleData& Bn = pd[kept[j]];  // read on the portable path only
      const double b_hinv = Wide ? bhinv[j] : Bn.hinv;
      const double b_m = Wide ? bm[j] : Bn.m;
      const double b_mg = Wide ? bmg[j] : Bn.m * Bn.g;
      const double b_p = Wide ? bp[j] : Bn.p;
      const double b_cf = Wide ? bcf[j] : Bn.cf;
      const double b_v0 = Wide ? bv0[j] : Bn.v[0];
      const double b_v1 = Wide ? bv1[j] : Bn.v[1];
      const double b_v2 = Wide ? bv2[j] : Bn.v[2];
      const double b_B0 = Mag ? (Wide ? bB0[j] : Bn.B[0]) : 0.0;
      const double b_B1 = Mag ? (Wide ? bB1[j] : Bn.B[1]) : 0.0;
      const double b_B2 = Mag ? (Wide ? bB2[j] : Bn.B[2]) : 0.0;
      const double b_rho = Diss ? (Wide ? brho[j] : Bn.rho) : 0.0;
      const double b_alpha = Diss ? (Wide ? balpha[j] : Bn.alpha_b) : 0.0;
      const double r2 = kr2[j];
      const double hinv_min = std::min(hinv_a, b_hinv);
      const bool inside = r2 * (hinv_min * hinv_min) < support2;  // r < support max(h_a, h_b)
      inside_count += inside;
      const double r = kr[j];
      const double rinv = krinv[j];  // 1/r, 0 for coincident particles: grad W(0) = 0
      const double e0 = kdx0[j] * rinv;
      const double e1 = D > 1 ? kdx1[j] * rinv : 0.0;
      const double e2 = D > 2 ? kdx2[j] * rinv : 0.0;
      const double dfa = Kern::df(r * hinv_a), dfb = Kern::df(r * b_hinv);
      const double fa = b_m * norm_a * dfa;  // m_b dW/dr(h_a)
      const double ga = fa * s_a;            // m_b dW/dr(h_a) / (Omega_a rho_a^2)
      const double gb = b_mg * dfb;     // m_b dW/dr(h_b) / (Omega_b rho_b^2)
      const double vab0 = va0 - b_v0, vab1 = va1 - b_v1, vab2 = va2 - b_v2;
      double vdote = vab0 * e0;
      if constexpr (D > 1) vdote += vab1 * e1;
      if constexpr (D > 2) vdote += vab2 * e2;
      vgrad += vdote * fa;
      const double approach = std::max(0.0, -vdote);
      const double vsig_ab = std::max(cf_a, b_cf) + approach;
      vsig = std::max(vsig, inside ? vsig_ab : 0.0);

      // isotropic stress -(P + B^2/2) I, plus the viscous pressure q of approaching pairs
      double pe = -(p_a * ga + b_p * gb);
      if constexpr (Diss) {
        // q = (1/2) rho v_sig w, w = max(0, -v_ab.e), v_sig = alpha c_f + beta w
        // (visc_on = 1/2 or 0: a factor, not a branch, so the loop stays vectorisable)
        const double qa = visc_on * rho_a * (alpha_v * cf_a + beta_v * approach) * approach;
        const double qb = visc_on * b_rho * (alpha_v * b_cf + beta_v * approach) * approach;
        pe -= qa * ga + qb * gb;
        heat += qa * ga * vdote;
      }
      acc0 += pe * e0;
      if constexpr (D > 1) acc1 += pe * e1;
      if constexpr (D > 2) acc2 += pe * e2;

      if constexpr (Mag) {
        double bae = Ba0 * e0, bbe = b_B0 * e0;
        if constexpr (D > 1) {
          bae += Ba1 * e1;
          bbe += b_B1 * e1;
        }
        if constexpr (D > 2) {
          bae += Ba2 * e2;
          bbe += b_B2 * e2;
        }
        const double ta = bae * ga, tb = bbe * gb;  // B B^T part of the stress
        acc0 += Ba0 * ta + b_B0 * tb;
        acc1 += Ba1 * ta + b_B1 * tb;
        acc2 += Ba2 * ta + b_B2 * tb;
        if constexpr (Corr) corr += ta + tb;
        const double bf = bae * fa;
        ind0 += vab0 * bf;
        ind1 += vab1 * bf;
        ind2 += vab2 * bf;
        div += (bae - bbe) * fa;
        if constexpr (Diss) {
          // resist_on = 1 or 0 (a factor, not a branch).
          // K_ab = (1/2) alpha_ab v_sig,ab m_b [dW_a/(Omega_a rho_a^2) + dW_b/(Omega_b rho_b^2)],
          // alpha_ab = (alpha_a + alpha_b)/2, v_sig,ab = (c_f,a + c_f,b)/2
          const double kab = resist_on * 0.125 * (alpha_a + b_alpha) * (cf_a + b_cf) * (ga + gb);
          const double bab0 = Ba0 - b_B0, bab1 = Ba1 - b_B1, bab2 = Ba2 - b_B2;
          res0 += kab * bab0;
          res1 += kab * bab1;
          res2 += kab * bab2;
          heat -= 0.5 * kab * (bab0 * bab0 + bab1 * bab1 + bab2 * bab2);
        }
      }
    }

    const double acc[3] = {acc0, acc1, acc2}, ind[3] = {ind0, ind1, ind2}, res[3] = {res0, res1, res2};
    for (int d = 0; d < D; ++d) c.xdot[a * D + d] = A.v[d];
    const double xi_corr = Corr ? xi_[a] * corr : 0.0;
    for (int k = 0; k < 3; ++k) c.vdot[a * 3 + k] = acc[k] - xi_corr * A.B[k];
    if constexpr (Mag) {
      const double inv_omega_rho = s_a * A.rho;  // 1 / (Omega rho)
      for (int k = 0; k < 3; ++k) {
        if (c.b_form)  // dB/dt = -1/(Omega rho) sum m_b [v_ab (B_a.gradW) - B_a (v_ab.gradW)]
          c.bdot[a * 3 + k] = -inv_omega_rho * (ind[k] - A.B[k] * vgrad) + A.rho * res[k];
        else           // d(B/rho)/dt = -1/(Omega rho^2) sum m_b v_ab (B_a.gradW)
          c.bdot[a * 3 + k] = -s_a * ind[k] + res[k];
      }
      const double divb = -inv_omega_rho * div;
      const double bmag = std::sqrt(A.B[0] * A.B[0] + A.B[1] * A.B[1] + A.B[2] * A.B[2]);
      fields_.divb[a] = divb;
      fields_.divb_err[a] = bmag > 0.0 ? h_a * std::abs(divb) / bmag : 0.0;
    } else {
      for (int k = 0; k < 3; ++k) c.bdot[a * 3 + k] = 0.0;
      fields_.divb[a] = 0.0;
      fields_.divb_err[a] = 0.0;
    }
    // du/dt = P_a/(Omega_a rho_a^2) sum m_b v_ab . grad W_a + heating
    if (c.udot) c.udot[a] = fields_.pressure[a] * s_a * vgrad + heat;
    fields_.vsig[a] = vsig;
    return {vsig > 0.0 ? h_a / vsig : std::numeric_limits<double>::infinity(), inside_count};
  }

  // ---- data ----------------------------------------------------------------------
  PhysicsOptions physics_;
  StateLayout layout_;
  std::size_t n_ = 0;
  Box<D> box_;
  std::vector<double> masses_;
  double skin_;
  NeighbourList<D> list_;
  bool brute_;
  std::vector<std::vector<std::uint32_t>> brute_lists_;
  std::size_t brute_builds_ = 0;
  std::vector<double> h_built_;  // h at the last list build (variable h only)
  double length_[D], half_length_[D];
  MinImage min_image_;
  bool periodic_[D];
  double hfact_pow_d_ = 1.0;

  std::vector<ParticleData> pd_;
  std::vector<PairScratch> scratch_;  // per thread (size_scratch)
  std::size_t scratch_builds_ = 0;    // list builds when scratch_ was last sized
  std::vector<int> status_;
  std::vector<double> xi_;
  ParticleFields fields_;
  bool any_field_ = false, any_xi_ = false;
  bool parallel_ = false;             // run the passes on OpenMP threads (update_parallel)
#if SPMODE_HAVE_AVX512_PATH
  bool wide_ = false;                 // the AVX-512 loops (the CPU has them, not opted out)
  // ... for the particles with at least this many listed neighbours: the vector path costs
  // ~200 cycles per particle more (horizontal sums of 14 accumulators, masks, calls), which
  // short lists do not win back (1D pulse, ~6 listed: +45 % CPU with it; 2D, ~24: -18 %).
  // The path then depends only on the list, so results stay the same for any thread count.
  static constexpr std::size_t kWideMinList = 12;
  bool use_wide(std::size_t a) const { return wide_ && neighbours(a).size() >= kWideMinList; }
#endif
  double courant_dt_ = std::numeric_limits<double>::infinity();
  std::string error_;
  SpmCounters counters_;
};

// SPM for one kernel and dimension; make_spm (spm.cpp) picks it with with_kernel, and the
// units CMakeLists.txt generates (spm_instances.cpp.in) instantiate it for every kernel.
template <KernelKind K, int D>
std::unique_ptr<SpmRhs> make_spm_kernel(const SchemeSetup& setup, const SpmOptions& options) {
  return std::make_unique<Spm<K, D>>(setup, options);
}

}  // namespace spmode::spm_detail
