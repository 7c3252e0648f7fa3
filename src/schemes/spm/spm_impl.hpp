#pragma once
// The pair loops below are `omp simd` loops, which GCC vectorises with selects for their
// comparisons under -fno-trapping-math (CMakeLists.txt). (The AVX-512 functions below
// contract a*b + c into FMAs, GCC's default where the target has FMA: their results differ
// from the portable loops' by round-off, and are deterministic. sqrt stays scalar in
// `omp simd` loops, hence sqrt_and_inverse below.)
// Private to the SPM implementation: the class template Spm<K, D> behind make_spm().
// Included only by src/spm_<kernel>.cpp, each of which instantiates one kernel in 1-3D.
// Equations: docs/method.md §2 and docs/spm.md (code units, mu0 = 1).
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
#include "schemes/spm/spm_rhs.hpp"
#include "schemes/spm/spm_pair.hpp"
#include "sph/sph_core.hpp"

namespace spmode::spm_detail {

inline double sq(double x) { return x * x; }
using sph::MinImage;
using sph::PairScratch;
using sph::ParticleData;
using sph::separation;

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

#if SPMODE_HAVE_AVX512_PATH
using simd::lanes_left;
using sph::min_image_avx512;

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

// One field (the double at `field` in each record) of the 8 records at byte offsets `off`
// from base, zero in the lanes `live` leaves out.
SPMODE_TARGET_V4 [[gnu::always_inline]] inline __m512d gather_field(const double* base, __mmask8 live,
                                                                    __m256i off, int field) {
  return _mm512_mask_i32gather_pd(_mm512_setzero_pd(), live, off, base + field, 8);
}

// The neighbour data of the kept pairs into columns, 8 records at a time by gathers
// (Clean: psi_b from the scheme's own array psi, Diss: alpha_visc,b from alpha_v where it is
// not nullptr, by index).
template <bool Mag, bool Diss, bool Clean>
SPMODE_TARGET_V4 void gather_avx512(const ParticleData* pd, const std::uint32_t* kept, std::size_t n,
                                    double* const* col, const double* psi, const double* alpha_v) {
  const double* const base = reinterpret_cast<const double*>(pd);
  constexpr int kHinv = offsetof(ParticleData, hinv) / 8, kG = offsetof(ParticleData, g) / 8,
                kP = offsetof(ParticleData, p) / 8, kM = offsetof(ParticleData, m) / 8,
                kAlpha = offsetof(ParticleData, alpha_b) / 8, kV = offsetof(ParticleData, v) / 8,
                kCf = offsetof(ParticleData, cf) / 8, kB = offsetof(ParticleData, B) / 8,
                kRho = offsetof(ParticleData, rho) / 8;
  for (std::size_t j = 0; j < n; j += 8) {
    const __mmask8 live = lanes_left(n - j);
    const __m256i idx = _mm256_maskz_loadu_epi32(live, kept + j);
    const __m256i off = _mm256_slli_epi32(idx, 4);
    using C = PairScratch::Column;
    const __m512d m = gather_field(base, live, off, kM);
    _mm512_store_pd(col[C::hinv] + j, gather_field(base, live, off, kHinv));
    _mm512_store_pd(col[C::m] + j, m);
    _mm512_store_pd(col[C::mg] + j, _mm512_mul_pd(m, gather_field(base, live, off, kG)));
    _mm512_store_pd(col[C::p] + j, gather_field(base, live, off, kP));
    _mm512_store_pd(col[C::cf] + j, gather_field(base, live, off, kCf));
    _mm512_store_pd(col[C::v0] + j, gather_field(base, live, off, kV));
    _mm512_store_pd(col[C::v1] + j, gather_field(base, live, off, kV + 1));
    _mm512_store_pd(col[C::v2] + j, gather_field(base, live, off, kV + 2));
    if constexpr (Mag) {
      _mm512_store_pd(col[C::B0] + j, gather_field(base, live, off, kB));
      _mm512_store_pd(col[C::B1] + j, gather_field(base, live, off, kB + 1));
      _mm512_store_pd(col[C::B2] + j, gather_field(base, live, off, kB + 2));
    }
    if constexpr (Diss) {
      _mm512_store_pd(col[C::rho] + j, gather_field(base, live, off, kRho));
      _mm512_store_pd(col[C::alpha_b] + j, gather_field(base, live, off, kAlpha));
      if (alpha_v)  // nullptr without dissipation (the Morris force reads rho alone)
        _mm512_store_pd(col[C::alpha_v] + j, _mm512_mask_i32gather_pd(_mm512_setzero_pd(), live, idx, alpha_v, 8));
    }
    if constexpr (Clean)
      _mm512_store_pd(col[C::psi] + j, _mm512_mask_i32gather_pd(_mm512_setzero_pd(), live, idx, psi, 8));
  }
}
#endif

template <KernelKind K, int D>
class Spm final : public SpmRhs {
  using Kern = Kernel<K, D>;
  using Core = sph::SphCore<K, D>;
  static constexpr double kSupport = Kern::support;

 public:
  Spm(const SchemeSetup& setup, const SpmOptions& options)
      : physics_(setup.physics), core_(setup, core_options(setup, options)), layout_(layout_for(setup)), active_(setup.active) {
    n_ = layout_.n;
    two_stage_ = options.two_stage;
    xi_.assign(n_, 0.0);
    if (physics_.cleaning) psi_.assign(n_, 0.0);
    // Each particle's viscosity alpha: the constant, or the switch's (particle_state).
    if (physics_.viscosity || physics_.resistivity) alpha_v_.assign(n_, physics_.alpha_visc);
  }

  const StateLayout& layout() const override { return layout_; }
  double courant_dt() const override { return courant_dt_; }
  const std::string& last_error() const override { return error_; }
  const ParticleFields& fields() const override { return core_.fields(); }
  std::span<const double> masses() const override { return core_.masses(); }
  const SpmCounters& counters() const override { return counters_; }
  NeighbourWork neighbour_work() const override { return core_.neighbour_work(); }

  Rebuild rebuild_neighbours(const double* y) override {
    const std::span<const double> x(y, n_ * D);
    const auto t0 = std::chrono::steady_clock::now();
    Rebuild r;
    core_.rebuild_lists(x);
    r.binning_seconds = core_.last_binning_seconds();
    r.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    return r;
  }

  void set_halo_hook(SpmHaloHook* hook) override {
    if (hook && !two_stage_) throw std::logic_error("SPM: a halo hook needs SpmOptions::two_stage");
    hook_ = hook;
  }

  std::size_t derived_width() const override { return 3; }

  void pack_derived(std::size_t a, double* out) const override {
    const ParticleFields& f = core_.fields();
    out[0] = f.h[a];
    out[1] = f.rho[a];
    out[2] = f.omega[a];
  }

  void unpack_derived(std::size_t a, const double* in) override {
    ParticleFields& f = core_.fields();
    f.h[a] = in[0];
    f.rho[a] = in[1];
    f.omega[a] = in[2];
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
  static sph::CoreOptions core_options(const SchemeSetup& setup, const SpmOptions& options) {
    const PhysicsOptions& physics = setup.physics;
    const bool switched = physics.resistivity && physics.resistivity_switch;
    if (options.two_stage && (switched || setup.active.empty()))
      throw std::invalid_argument(switched ? "SPM: the two-stage halo does not take the resistivity switch"
                                           : "SPM: the two-stage halo needs active flags");
    sph::CoreOptions c;
    // The active particles' force sums read their neighbours' particle state (1 hop); the
    // resistivity switch's |grad B| of those neighbours reads theirs (2). Two stages: the
    // neighbours' state comes from their owners (0).
    c.density_reach = options.two_stage ? 0 : switched ? 2 : 1;
    c.scheme = "SPM";
    // Sorted: the sums' order then follows from the state alone (docs/spm.md, determinism).
    c.order = ListOrder::ascending;
    c.brute_force = options.brute_force_neighbours;
    c.portable = options.portable_force_loop;
    return c;
  }

  // sigma h^-(D+1) = sigma hinv^(D+1)
  static double dw_norm(double hinv) { return Kern::sigma * detail::ipow<D>(hinv) * hinv; }

  std::span<const std::uint32_t> neighbours(std::size_t a) const { return core_.neighbours(a); }
#if SPMODE_HAVE_AVX512_PATH
  bool use_wide(std::size_t a) const { return core_.use_wide(a); }
#endif
  std::string where(std::size_t a) const { return core_.where(a); }

  // What the core's passes did, into this scheme's counters.
  void copy_core_counters() {
    const sph::CoreCounters& c = core_.counters();
    counters_.density_passes = c.density_passes;
    counters_.h_rebuild_redos = c.h_rebuild_redos;
    counters_.threaded = c.threaded;
  }

  // ---- the evaluation ------------------------------------------------------------
  int evaluate_impl(const double* y, double* ydot) {
    const std::span<const double> x(y, n_ * D);
    if (int rc = core_.load(y, layout_, error_); rc != 0) return rc;
    core_.update_lists(x);  // for the current positions and the current (or last) h
    const int density_rc = core_.density(x, error_);
    copy_core_counters();
    if (density_rc != 0) return density_rc;
    if (int rc = particle_state(y); rc != 0) return rc;
    state_ = y;
    if (!hook_) {
      core_.size_scratch();
      forces(ydot, Phase::all);
    } else if (int rc = two_stage_forces(x, ydot); rc != 0) {
      return rc;
    }
    counters_.listed_pairs = core_.listed_pairs();
    counters_.neighbour_builds = core_.builds();
    return 0;
  }

  // Which active particles a force pass computes: all, those whose listed neighbours are
  // all active (interior_), or the others.
  enum class Phase { all, interior, rest };
  bool selected(std::size_t a, Phase phase) const {
    if (!active_.empty() && !active_[a]) return false;  // a neighbour only (SchemeSetup::active)
    return phase == Phase::all || (phase == Phase::interior) == (interior_[a] != 0);
  }

  // The inactive particles' records from the hook (variable h: their new h may need a
  // wider list, which the own sums then also get: they stay the same, the pairs inside
  // the support being the same), then the forces; with the hook's overlap the interior
  // particles' forces first, while the records travel. A list rebuilt for a new h may
  // give an interior particle an inactive neighbour its earlier list lacked (within the
  // neighbour's grown support): then every active particle's force is computed again.
  int two_stage_forces(std::span<const double> x, double* ydot) {
    if (int rc = hook_->begin(*this); rc != 0) return rc;
    const bool split = hook_->overlap();
    if (split) {
      mark_interior();
      core_.size_scratch();
      forces(ydot, Phase::interior);
    }
    if (int rc = hook_->finish(*this); rc != 0) return rc;
    if (int rc = particle_state(state_, true); rc != 0) return rc;  // the inactive ones' P, c_f, ... from their rho, h
    const bool rebuilt = core_.cover_new_h(x);
    counters_.cover_rebuilds += rebuilt ? 1 : 0;
    core_.size_scratch();
    forces(ydot, split && !rebuilt ? Phase::rest : Phase::all);
    return 0;
  }

  // interior_: the active particles none of whose listed neighbours is inactive.
  void mark_interior() {
    if (interior_builds_ == core_.builds()) return;
    interior_.assign(n_, 0);
    for (std::size_t a = 0; a < n_; ++a) {
      if (!active_[a]) continue;
      const std::span<const std::uint32_t> nb = neighbours(a);
      interior_[a] = std::all_of(nb.begin(), nb.end(), [&](std::uint32_t b) { return active_[b] != 0; }) ? 1 : 0;
    }
    interior_builds_ = core_.builds();
  }

  // The force pass over the particles of `phase`, in the loop the flags pick.
  void forces(double* ydot, Phase phase) {
    phase_ = phase;
    // Cleaning with psi != 0 somewhere needs the magnetic terms even where B = 0.
    const bool magnetic = any_field_ || any_psi_;
    const bool correction = magnetic && any_xi_;
    const bool dissipation = physics_.viscosity || (physics_.resistivity && magnetic);
    const bool morris = physics_.stress_fix == StressFix::morris;
    if (magnetic && physics_.resistivity && physics_.resistivity_switch) resistivity_switch();

    if (magnetic && physics_.cleaning) {
      if (morris) force_magnetic<true, true>(ydot, correction, dissipation);
      else force_magnetic<true, false>(ydot, correction, dissipation);
    } else if (magnetic) {
      if (morris) force_magnetic<false, true>(ydot, correction, dissipation);
      else force_magnetic<false, false>(ydot, correction, dissipation);
    } else {
      if (dissipation) force<false, false, true, false>(ydot);
      else force<false, false, false, false>(ydot);
      if (physics_.cleaning) {  // B = 0 and psi = 0 everywhere: psi stays 0
        double* psidot = ydot + layout_.offset(Block::cleaning);
        for (std::size_t a = 0; a < n_; ++a) psidot[a] = 0.0;
      }
    }
  }

  template <bool Clean, bool Morris>
  void force_magnetic(double* ydot, bool correction, bool dissipation) {
    const bool transverse = physics_.resistivity && physics_.resistivity_signal == ResistivitySignal::transverse;
    if (correction) {
      if (dissipation && transverse) force<true, true, true, Clean, Morris, true>(ydot);
      else if (dissipation) force<true, true, true, Clean, Morris>(ydot);
      else force<true, true, false, Clean, Morris>(ydot);
    } else {
      if (dissipation && transverse) force<true, false, true, Clean, Morris, true>(ydot);
      else if (dissipation) force<true, false, true, Clean, Morris>(ydot);
      else force<true, false, false, Clean, Morris>(ydot);
    }
  }

  // Per-particle P, B, sound and fast speeds, xi; flags for the force loop. Of the
  // particles whose density was computed, or (inactive, two stages) of the inactive ones,
  // whose rho, h and Omega came in (unpack_derived): their flags are added.
  int particle_state(const double* y, bool inactive = false) {
    ParticleData* const pd = core_.particles().data();
    ParticleFields& fields = core_.fields();
    const double* bstate = y + layout_.offset(Block::magnetic);
    const double* u = layout_.has_energy ? y + layout_.offset(Block::energy) : nullptr;
    const bool b_over_rho = physics_.induction == Induction::b_over_rho;
    const bool adiabatic = physics_.eos == EosKind::adiabatic;
    const double cs2 = physics_.cs * physics_.cs, gamma = physics_.gamma;
    const double alpha_b = physics_.alpha_resist;
    // psi/c_h (the state) and the cleaning speed factor (docs/spm.md, "Divergence cleaning")
    const double* psi_over_ch = layout_.has_cleaning ? y + layout_.offset(Block::cleaning) : nullptr;
    const double ch_factor = physics_.cleaning_speed;
    // the viscosity switch's alpha (the state), used clamped to [alpha_min, alpha_max]
    const double* alpha_state = layout_.has_alpha_visc ? y + layout_.offset(Block::alpha_visc) : nullptr;
    const double alpha_min = physics_.alpha_visc_min, alpha_max = physics_.alpha_visc;
    int any_field = 0, any_xi = 0, any_psi = 0;
    std::size_t first_bad = n_;
    double tensile = 0.0;  // max_a (B_a^2/2 - P_a, 0): the largest tensile stress
    const bool morris = physics_.stress_fix == StressFix::morris;
#pragma omp parallel for schedule(static) reduction(| : any_field, any_xi, any_psi) reduction(min : first_bad) \
    reduction(max : tensile) if (core_.parallel())
    for (std::size_t a = 0; a < n_; ++a) {
      if (inactive ? active_[a] != 0 : !core_.density_needed(a)) continue;  // no density there: read by no sum
      ParticleData& P = pd[a];
      const double rho = fields.rho[a];
      P.hinv = 1.0 / fields.h[a];
      P.rho = rho;
      P.g = dw_norm(P.hinv) / (fields.omega[a] * rho * rho);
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
      P.p = morris ? pressure : pressure + 0.5 * b2;  // Morris: B^2/2 in its magnetic stress
      tensile = std::max(tensile, 0.5 * b2 - pressure);
      P.cf = std::sqrt(c2 + b2 / rho);
      P.alpha_b = alpha_b;
      if (psi_over_ch) {  // psi = c_h (psi/c_h), c_h = cleaning_speed * c_f
        psi_[a] = ch_factor * P.cf * psi_over_ch[a];
        if (!std::isfinite(psi_[a])) first_bad = std::min(first_bad, a);
        if (psi_[a] != 0.0) any_psi |= 1;
      }
      if (alpha_state) {
        if (!std::isfinite(alpha_state[a])) first_bad = std::min(first_bad, a);
        alpha_v_[a] = std::clamp(alpha_state[a], alpha_min, alpha_max);
      }
      xi_[a] = xi_for(physics_, pressure, b2);
      if (xi_[a] != 0.0) any_xi |= 1;
      fields.pressure[a] = pressure;
    }
    if (first_bad < n_) {
      error_ = "SPM: " + where(first_bad) +
               (adiabatic && !(u[first_bad] >= 0.0)
                    ? " has negative or non-finite internal energy u = " + std::to_string(u[first_bad])
                    : std::string(" has a non-finite magnetic field, cleaning field or viscosity alpha"));
      return 1;
    }
    if (physics_.stress_fix == StressFix::max_stress) {
      // sigma over all particles: an MPI rank's hook reduces it over the ranks (the
      // inactive particles, the ghosts, then get the sigma of the active pass).
      if (!inactive) sigma_ = hook_ ? hook_->max_stress(tensile) : tensile;
      subtract_stress(sigma_, inactive);
    }
    any_field_ = (inactive && any_field_) || any_field != 0;
    any_xi_ = (inactive && any_xi_) || any_xi != 0;
    any_psi_ = (inactive && any_psi_) || any_psi != 0;
    return 0;
  }

  // max_stress (Monaghan 2000, as ndspmhd): the stress of every particle less the largest
  // tensile stress, T - sigma I, i.e. sigma added to the isotropic P + B^2/2 of the pair
  // terms. sigma is one number per evaluation, so the momentum equation stays symmetric; it
  // is a max over particles, so f is not smooth where the argmax particle changes
  // (docs/method.md §2, "Stress fixes").
  // Added to every particle, or (inactive) to the inactive ones only, whose records the
  // pass after the hook's finish() has just set.
  void subtract_stress(double sigma, bool inactive) {
    if (!(sigma > 0.0)) return;
    ParticleData* const pd = core_.particles().data();
#pragma omp parallel for schedule(static) if (core_.parallel())
    for (std::size_t a = 0; a < n_; ++a)
      if (!inactive || !active_[a]) pd[a].p += sigma;
  }

  // Tricco & Price (2013) switch: alpha_B,a = min(h_a |grad B|_a / |B_a|, alpha_resist),
  // |grad B| the Frobenius norm of (grad B)_a = -1/(Omega_a rho_a) sum_b m_b (B_a - B_b) (x) grad_a W_ab(h_a).
  void resistivity_switch() {
    ParticleData* const pd = core_.particles().data();
    const ParticleFields& fields = core_.fields();
    const double alpha_max = physics_.alpha_resist;
#pragma omp parallel for schedule(static) if (core_.parallel())
    for (std::size_t a = 0; a < n_; ++a) {
      if (!core_.within_reach(a, 1)) continue;  // only the active particles' neighbours' is read
      const ParticleData& A = pd[a];
      const MinImage<D> mi = core_.min_image();
      const double h = fields.h[a], r2max = sq(kSupport * h);
      double g[D][3] = {};
      for (std::uint32_t b : neighbours(a)) {
        const ParticleData& B = pd[b];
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
      const double grad = std::sqrt(norm2) / (fields.omega[a] * A.rho);  // 1/(Omega rho)
      pd[a].alpha_b = b2 > 0.0 ? std::min(alpha_max, h * grad / std::sqrt(b2)) : alpha_max;
    }
  }

  // Loop-invariant inputs of the force loop, set once per evaluation.
  struct ForceSetup {
    double* xdot;
    double* vdot;
    double* bdot;
    double* udot;  // nullptr without an energy equation
    double* psidot;              // d(psi/c_h)/dt, nullptr without cleaning
    const double* psi_over_ch;   // the state's psi/c_h, nullptr without cleaning
    double* alphadot;            // d alpha/dt of the viscosity switch, nullptr without it
    const double* alpha_state;   // the state's alpha, nullptr without the switch
    bool b_form;
    PairCoefficients coeffs;
  };
  // What one particle adds to the loop's reductions.
  struct ForceResult {
    double dt;          // h_a / v_sig,a (infinity for v_sig = 0)
    std::size_t pairs;  // pairs inside support max(h_a, h_b)
  };
  // Particle a's sums over its pairs (pair_sums).
  struct PairSums {
    double acc[3];  // dv_a/dt without the correction
    double ind[3];  // sum m_b v_ab (B_a . G^a_ab)
    double res[3];  // resistive sum K_ab B_ab
    double corr;    // symmetric div B / rho operator D_a
    double div;     // sum m_b (B_a - B_b) . G^a_ab
    double vgrad;   // sum m_b v_ab . G^a_ab  (= Omega_a drho_a/dt)
    double heat;    // dissipative heating
    double grad_psi[3];  // sum (psi_a G_a + psi_b G_b) e = (grad psi)_a / rho_a (cleaning)
    double vsig;
    std::size_t inside;
  };

  // The force loop (docs/spm.md), gather form: particle a sums over its own neighbours
  // and writes only its own derivatives. Template flags: Mag (any B != 0, or psi != 0
  // with cleaning), Corr (any xi_a != 0), Diss (viscosity, or resistivity with B), Clean
  // (divergence cleaning, with Mag).
  template <bool Mag, bool Corr, bool Diss, bool Clean, bool Morris = false, bool Tr = false>
  void force(double* ydot) {
    ForceSetup c;
    c.xdot = ydot;
    c.vdot = ydot + layout_.offset(Block::velocity);
    c.bdot = ydot + layout_.offset(Block::magnetic);
    c.udot = layout_.has_energy ? ydot + layout_.offset(Block::energy) : nullptr;
    c.psidot = layout_.has_cleaning ? ydot + layout_.offset(Block::cleaning) : nullptr;
    c.psi_over_ch = layout_.has_cleaning ? state_ + layout_.offset(Block::cleaning) : nullptr;
    c.alphadot = layout_.has_alpha_visc ? ydot + layout_.offset(Block::alpha_visc) : nullptr;
    c.alpha_state = layout_.has_alpha_visc ? state_ + layout_.offset(Block::alpha_visc) : nullptr;
    c.b_form = physics_.induction == Induction::b;
    c.coeffs.beta_v = physics_.beta_visc;
    c.coeffs.visc_on = physics_.viscosity ? 0.5 : 0.0;
    c.coeffs.resist_on = physics_.resistivity ? 1.0 : 0.0;
    double min_dt = std::numeric_limits<double>::infinity();
    std::size_t pairs = 0;
#pragma omp parallel if (core_.parallel())
    {
      PairScratch& S = core_.scratch(omp_get_thread_num());
#pragma omp for schedule(static) reduction(min : min_dt) reduction(+ : pairs)
      for (std::size_t a = 0; a < n_; ++a) {
        if (!selected(a, phase_)) continue;
#if SPMODE_HAVE_AVX512_PATH
        const ForceResult r = use_wide(a) ? force_particle_avx512<Mag, Corr, Diss, Clean, Morris, Tr>(a, S, c)
                                          : force_particle<Mag, Corr, Diss, Clean, Morris, Tr>(a, S, c);
#else
        const ForceResult r = force_particle<Mag, Corr, Diss, Clean, Morris, Tr>(a, S, c);
#endif
        min_dt = std::min(min_dt, r.dt);
        pairs += r.pairs;
      }
    }  // omp parallel
    const bool second = phase_ == Phase::rest;  // the interior's pass came first
    courant_dt_ = second ? std::min(courant_dt_, min_dt) : min_dt;
    counters_.force_pairs = second ? counters_.force_pairs + pairs : pairs;
  }

  // The forces on one particle a, in two passes. (1) Compaction: the list holds every
  // pair within support max(h_a, h_b) + skin; those beyond support max(h_a, h_b)
  // (1 + 1e-12) have q_a, q_b >= support, where f' is exactly 0, so they would add exact
  // zeros: keep the others (index, dx, r^2) in this thread's scratch (~30% fewer pairs
  // with a 10% skin), then r and 1/r of the kept pairs. (2) The pair terms (pair_sums)
  // over the kept pairs, an `omp simd` loop with all sums as reductions. On the AVX-512
  // path (force_particle_avx512) the compaction is a vector loop (gathers, vcompress),
  // the kept neighbours' data are gathered into aligned columns and GCC vectorises the
  // pair loop 8 wide with FMAs; the portable path (SSE2) reads the records in the loop.
  // Only vsig and the pair count test the exact support.
  template <bool Mag, bool Corr, bool Diss, bool Clean, bool Morris, bool Tr>
  ForceResult force_particle(std::size_t a, PairScratch& S, const ForceSetup& c) {
    const std::size_t count = compact<Mag, Diss || Morris, Clean, false>(a, S);
    const PairSelf self = pair_self<Clean>(a);
    return finish<Mag, Corr, Clean>(a, self, pair_sums<Mag, Corr, Diss, Clean, false, Morris, Tr>(self, S, count, c.coeffs), c);
  }
#if SPMODE_HAVE_AVX512_PATH
  template <bool Mag, bool Corr, bool Diss, bool Clean, bool Morris, bool Tr>
  SPMODE_TARGET_V4 ForceResult force_particle_avx512(std::size_t a, PairScratch& S, const ForceSetup& c) {
    const std::size_t count = compact<Mag, Diss || Morris, Clean, true>(a, S);
    const PairSelf self = pair_self<Clean>(a);
    return finish<Mag, Corr, Clean>(a, self, pair_sums<Mag, Corr, Diss, Clean, true, Morris, Tr>(self, S, count, c.coeffs), c);
  }
#endif

  // Pass (1): the kept pairs' index, dx, r^2, r, 1/r into the scratch; Wide: by the
  // AVX-512 data movement, which also gathers the neighbours' data into columns (Diss: rho
  // and alpha_b too, which the Morris force also reads).
  template <bool Mag, bool Diss, bool Clean, bool Wide>
  [[gnu::always_inline]] inline std::size_t compact(std::size_t a, PairScratch& S) const {
    constexpr double keep2 = kSupport * kSupport * (1.0 + 1e-12);
    const ParticleData* const pd = core_.particles().data();
    const ParticleData& A = pd[a];
    const MinImage<D> mi = core_.min_image();
    using C = PairScratch::Column;
    std::uint32_t* const kept = S.index.data();
    double* const kr2 = S.column(C::r2);
    const std::span<const std::uint32_t> nb = neighbours(a);
    std::size_t count = 0;
#if SPMODE_HAVE_AVX512_PATH
    if constexpr (Wide) {
      double* col[PairScratch::kColumns];
      for (int k = 0; k < PairScratch::kColumns; ++k) col[k] = S.column(k);
      count = compact_avx512<D>(pd, nb.data(), nb.size(), A.x, A.hinv, mi.period, mi.half, keep2, kept, col, kr2);
      sqrt_and_inverse_avx512(kr2, S.column(C::r), S.column(C::rinv), count);
      gather_avx512<Mag, Diss, Clean>(pd, kept, count, col, psi_.data(),
                                      alpha_v_.empty() ? nullptr : alpha_v_.data());
    }
#endif
    if constexpr (!Wide) {
      double* const kdx[3] = {S.column(C::dx0), S.column(C::dx1), S.column(C::dx2)};
      for (std::uint32_t b : nb) {
        const ParticleData& B = pd[b];
        double dx[D];
        const double r2 = separation(mi, A.x, B.x, dx);
        const double hinv_min = std::min(A.hinv, B.hinv);
        kept[count] = b;
        for (int d = 0; d < D; ++d) kdx[d][count] = dx[d];
        kr2[count] = r2;
        count += r2 * (hinv_min * hinv_min) < keep2;  // branch-free compaction
      }
      sqrt_and_inverse(kr2, S.column(C::r), S.column(C::rinv), count);
    }
    return count;
  }

  template <bool Clean>
  [[gnu::always_inline]] inline PairSelf pair_self(std::size_t a) const {
    const ParticleData& A = core_.particles()[a];
    PairSelf s;
    s.hinv = A.hinv;
    s.cf = A.cf;
    s.p = A.p;
    s.rho = A.rho;
    s.alpha_b = A.alpha_b;
    for (int k = 0; k < 3; ++k) {
      s.v[k] = A.v[k];
      s.B[k] = A.B[k];
    }
    s.norm = dw_norm(A.hinv);
    s.s = 1.0 / (core_.fields().omega[a] * A.rho * A.rho);
    s.psi = Clean ? psi_[a] : 0.0;
    s.alpha_v = alpha_v_.empty() ? 0.0 : alpha_v_[a];
    return s;
  }

  // Pass (2): the pair terms (spm_pair_terms, spm_pair.hpp: momentum with the full
  // stress, the correction's D_a, induction, energy, viscosity and resistivity) over the
  // kept pairs, summed. The neighbour data come from the gathered columns (Wide) or from
  // the records; the simd loop reads nothing through `this`.
  template <bool Mag, bool Corr, bool Diss, bool Clean, bool Wide, bool Morris = false, bool Tr = false>
  [[gnu::always_inline]] inline PairSums pair_sums(const PairSelf& self, PairScratch& S, std::size_t count,
                                                   const PairCoefficients& coeffs) const {
    const ParticleData* const pd = core_.particles().data();
    const std::uint32_t* const kept = S.index.data();
    using C = PairScratch::Column;
    const double* const col_dx0 = S.column(C::dx0);
    const double* const col_dx1 = S.column(C::dx1);
    const double* const col_dx2 = S.column(C::dx2);
    const double* const col_r2 = S.column(C::r2);
    const double* const col_r = S.column(C::r);
    const double* const col_rinv = S.column(C::rinv);
    const double* const col_hinv = S.column(C::hinv);
    const double* const col_m = S.column(C::m);
    const double* const col_mg = S.column(C::mg);
    const double* const col_p = S.column(C::p);
    const double* const col_cf = S.column(C::cf);
    const double* const col_v0 = S.column(C::v0);
    const double* const col_v1 = S.column(C::v1);
    const double* const col_v2 = S.column(C::v2);
    const double* const col_B0 = S.column(C::B0);
    const double* const col_B1 = S.column(C::B1);
    const double* const col_B2 = S.column(C::B2);
    const double* const col_rho = S.column(C::rho);
    const double* const col_alpha = S.column(C::alpha_b);
    const double* const col_psi = S.column(C::psi);
    const double* const col_alpha_v = S.column(C::alpha_v);
    const double* const psi_of = psi_.data();  // portable path: psi_b and alpha_v,b by index
    const double* const alpha_v_of = alpha_v_.data();
    const PairSelf a = self;
    const PairCoefficients c = coeffs;
    double acc0 = 0.0, acc1 = 0.0, acc2 = 0.0, ind0 = 0.0, ind1 = 0.0, ind2 = 0.0;
    double res0 = 0.0, res1 = 0.0, res2 = 0.0, corr = 0.0, div = 0.0, vgrad = 0.0, heat = 0.0;
    double gp0 = 0.0, gp1 = 0.0, gp2 = 0.0;
    double vsig = a.cf;
    std::size_t inside = 0;
#pragma omp simd reduction(+ : acc0, acc1, acc2, ind0, ind1, ind2, res0, res1, res2, corr, div, vgrad, \
                               heat, gp0, gp1, gp2, inside) reduction(max : vsig)
    for (std::size_t j = 0; j < count; ++j) {
      const ParticleData& Bn = pd[kept[j]];  // read on the portable path only
      PairNeighbour b;
      b.hinv = Wide ? col_hinv[j] : Bn.hinv;
      b.m = Wide ? col_m[j] : Bn.m;
      b.mg = Wide ? col_mg[j] : Bn.m * Bn.g;
      b.p = Wide ? col_p[j] : Bn.p;
      b.cf = Wide ? col_cf[j] : Bn.cf;
      b.v[0] = Wide ? col_v0[j] : Bn.v[0];
      b.v[1] = Wide ? col_v1[j] : Bn.v[1];
      b.v[2] = Wide ? col_v2[j] : Bn.v[2];
      b.B[0] = Mag ? (Wide ? col_B0[j] : Bn.B[0]) : 0.0;
      b.B[1] = Mag ? (Wide ? col_B1[j] : Bn.B[1]) : 0.0;
      b.B[2] = Mag ? (Wide ? col_B2[j] : Bn.B[2]) : 0.0;
      b.rho = Diss || Morris ? (Wide ? col_rho[j] : Bn.rho) : 0.0;
      b.alpha_b = Diss ? (Wide ? col_alpha[j] : Bn.alpha_b) : 0.0;
      b.psi = Clean ? (Wide ? col_psi[j] : psi_of[kept[j]]) : 0.0;
      b.alpha_v = Diss ? (Wide ? col_alpha_v[j] : alpha_v_of[kept[j]]) : 0.0;
      PairGeometry g;
      g.r2 = col_r2[j];
      g.r = col_r[j];
      const double rinv = col_rinv[j];  // 1/r, 0 for coincident particles: grad W(0) = 0
      g.e[0] = col_dx0[j] * rinv;
      g.e[1] = D > 1 ? col_dx1[j] * rinv : 0.0;
      g.e[2] = D > 2 ? col_dx2[j] * rinv : 0.0;

      const PairTerms t = spm_pair_terms<Kern, D, Mag, Corr, Diss, Clean, Morris, Tr>(a, b, g, c);

      inside += t.inside;
      vgrad += t.vgrad;
      vsig = std::max(vsig, t.vsig);
      acc0 += t.acc_iso[0];
      if constexpr (D > 1) acc1 += t.acc_iso[1];
      if constexpr (D > 2) acc2 += t.acc_iso[2];
      if constexpr (Diss) heat += t.heat_visc;
      if constexpr (Mag) {
        acc0 += t.acc_mag[0];
        acc1 += t.acc_mag[1];
        acc2 += t.acc_mag[2];
        if constexpr (Corr) corr += t.corr;
        ind0 += t.ind[0];
        ind1 += t.ind[1];
        ind2 += t.ind[2];
        div += t.div;
        if constexpr (Diss) {
          res0 += t.res[0];
          res1 += t.res[1];
          res2 += t.res[2];
          heat -= t.heat_res;
        }
        if constexpr (Clean) {
          gp0 += t.grad_psi[0];
          if constexpr (D > 1) gp1 += t.grad_psi[1];
          if constexpr (D > 2) gp2 += t.grad_psi[2];
        }
      }
    }

    return {{acc0, acc1, acc2}, {ind0, ind1, ind2}, {res0, res1, res2}, corr, div, vgrad, heat,
            {gp0, gp1, gp2}, vsig, inside};
  }

  // Particle a's derivatives from its sums (docs/spm.md): dx/dt = v, dv/dt with the
  // correction -xi_a B_a D_a, the induction in the chosen form (with -grad psi when
  // cleaning), du/dt, d(psi/c_h)/dt; and div B, vsig.
  // (Inlined into each force_particle: on the AVX-512 path GCC contracts it into FMAs.)
  template <bool Mag, bool Corr, bool Clean>
  [[gnu::always_inline]] inline ForceResult finish(std::size_t a, const PairSelf& self, const PairSums& s, const ForceSetup& c) {
    ParticleFields& fields = core_.fields();
    const double h_a = fields.h[a], s_a = self.s, rho_a = self.rho;
    const double* const B = self.B;
    for (int d = 0; d < D; ++d) c.xdot[a * D + d] = self.v[d];
    const double xi_corr = Corr ? xi_[a] * s.corr : 0.0;
    for (int k = 0; k < 3; ++k) c.vdot[a * 3 + k] = s.acc[k] - xi_corr * B[k];
    if constexpr (Mag) {
      const double inv_omega_rho = s_a * rho_a;  // 1 / (Omega rho)
      for (int k = 0; k < 3; ++k) {
        if (c.b_form)  // dB/dt = -1/(Omega rho) sum m_b [v_ab (B_a.gradW) - B_a (v_ab.gradW)]
          c.bdot[a * 3 + k] = -inv_omega_rho * (s.ind[k] - B[k] * s.vgrad) + rho_a * s.res[k];
        else           // d(B/rho)/dt = -1/(Omega rho^2) sum m_b v_ab (B_a.gradW)
          c.bdot[a * 3 + k] = -s_a * s.ind[k] + s.res[k];
      }
      const double divb = -inv_omega_rho * s.div;
      const double bmag = std::sqrt(B[0] * B[0] + B[1] * B[1] + B[2] * B[2]);
      fields.divb[a] = divb;
      fields.divb_err[a] = bmag > 0.0 ? h_a * std::abs(divb) / bmag : 0.0;
      if constexpr (Clean) {
        // -grad psi in the induction: d(B/rho)/dt -= (grad psi)/rho, dB/dt -= grad psi
        const double to_b = c.b_form ? rho_a : 1.0;
        for (int k = 0; k < 3; ++k) c.bdot[a * 3 + k] -= to_b * s.grad_psi[k];
        // Tricco, Price & Bate (2016): d(psi/c_h)/dt = -c_h div B - (psi/c_h)/tau
        // - (1/2)(psi/c_h) div v, tau = h/(sigma c_h), div v = -Omega_a drho_a/dt/(Omega_a rho_a)
        const double ch = physics_.cleaning_speed * self.cf, phi = c.psi_over_ch[a];
        const double divv = -inv_omega_rho * s.vgrad;
        c.psidot[a] = -ch * divb - physics_.cleaning_decay * ch / h_a * phi - 0.5 * phi * divv;
      }
    } else {
      for (int k = 0; k < 3; ++k) c.bdot[a * 3 + k] = 0.0;
      fields.divb[a] = 0.0;
      fields.divb_err[a] = 0.0;
    }
    // du/dt = P_a/(Omega_a rho_a^2) sum m_b v_ab . grad W_a + heating
    if (c.udot) c.udot[a] = fields.pressure[a] * s_a * s.vgrad + s.heat;
    if (c.alphadot) c.alphadot[a] = viscosity_switch_rate(c.alpha_state[a], -s_a * rho_a * s.vgrad, self.cf, h_a);
    fields.vsig[a] = s.vsig;
    // Courant limit: the cleaning wave (c_h) too, where it outruns the signal speed
    const double v_limit = Clean ? std::max(s.vsig, physics_.cleaning_speed * self.cf) : s.vsig;
    return {v_limit > 0.0 ? h_a / v_limit : std::numeric_limits<double>::infinity(), s.inside};
  }

  // Morris & Monaghan (1997), with the source limited by (alpha_max - alpha) (Rosswog et al.
  // 2000): d alpha/dt = -(alpha - alpha_min)/tau + max(-div v, 0)(alpha_max - alpha),
  // tau = h/(sigma c_f). Both terms point back into [alpha_min, alpha_max] from outside,
  // so the exact solution stays inside (docs/spm.md, "Viscosity switch").
  double viscosity_switch_rate(double alpha, double divv, double cf, double h) const {
    const double decay = physics_.viscosity_decay * cf / h;
    return -(alpha - physics_.alpha_visc_min) * decay + std::max(0.0, -divv) * (physics_.alpha_visc - alpha);
  }

  // ---- data ----------------------------------------------------------------------
  PhysicsOptions physics_;
  Core core_;  // particles, lists, density and h (src/sph/sph_core.hpp)
  StateLayout layout_;
  std::size_t n_ = 0;
  std::vector<unsigned char> active_;  // empty: every particle's forces
  bool two_stage_ = false;             // SpmOptions::two_stage
  SpmHaloHook* hook_ = nullptr;        // the two-stage exchange (not owned)
  double sigma_ = 0.0;                 // max_stress: this evaluation's largest tensile stress
  Phase phase_ = Phase::all;           // of the force pass in progress
  std::vector<unsigned char> interior_;  // mark_interior
  std::size_t interior_builds_ = std::numeric_limits<std::size_t>::max();  // core_.builds() at mark_interior
  std::vector<double> xi_;
  std::vector<double> psi_;  // psi = c_h (psi/c_h) per particle (cleaning only)
  std::vector<double> alpha_v_;  // viscosity alpha per particle (with viscosity or resistivity)
  const double* state_ = nullptr;  // the state of the evaluation in progress
  bool any_field_ = false, any_xi_ = false, any_psi_ = false;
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
