#pragma once
// Private to the GSPM implementation: the class template Gspm<K, D> behind make_gspm().
// Equations: include/spmode/schemes/gspm/gspm.hpp, docs/method.md §3 and docs/gspm.md.
// The SPH core first: its floating-point options then hold for everything below
// (sph_core.hpp).
#include "sph/sph_core.hpp"

#include <omp.h>

#include "core/simd_dispatch.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "spmode/core/box.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/neighbours/neighbours.hpp"
#include "schemes/gspm/gspm_pair.hpp"
#include "spmode/schemes/gspm/riemann.hpp"
#include "schemes/gspm/riemann_wide.hpp"
#include "spmode/schemes/gspm/gspm.hpp"
#include "schemes/gspm/gspm_rhs.hpp"
#include "spmode/schemes/spm/spm.hpp"  // xi_for (the shared xi policies)

namespace spmode::gspm_detail {

// GspmOptions::low_beta_blend only: plasma beta below which the adiabatic energy equation
// leaves the exactly conservative form (w = 1 above kBetaExact, 0 below kBetaGas;
// docs/gspm.md §5).
inline constexpr double kBetaExact = 0.1;
inline constexpr double kBetaGas = 0.05;

// The per-particle passes (gradient, solve_particle, pair_sums) are always_inline bodies
// with x86-64-v4 twins (SPMODE_TARGET_V4, and the solver's solve_mhd_riemann_v4), chosen
// once by simd::cpu_has_avx512(): the same code compiled with AVX-512 and FMA, ~1.25x
// faster on the 3D pulse and different from the portable build by round-off only
// (docs/gspm.md, "Cost in 3D"). SPMODE_PORTABLE_SIMD=1 selects the portable build.
template <KernelKind K, int D>
class Gspm final : public GspmRhs {
  using Kern = Kernel<K, D>;
  using Core = sph::SphCore<K, D>;

 public:
  Gspm(const SchemeSetup& setup, const GspmOptions& options, const GspmTestOptions& test)
      : physics_(setup.physics),
        core_(setup, core_options(options, test)),
        width_(options.force_kernel == GspmForceKernel::sqrt2_h ? std::sqrt(2.0) : 1.0),
        list_support_(width_ * Kern::support),
        interp_(volume_interpolation_from_name(setup.physics.gspm_interpolation)),
        options_(resolved(options, setup.physics)) {
    layout_ = layout_for(setup);
    n_ = layout_.n;
    riemann_.isothermal = physics_.eos == EosKind::isothermal;
    riemann_.cs = physics_.cs;
    riemann_.gamma = physics_.gamma;
    part_.resize(n_);
    grad_.assign(n_ * kNumQ * D, 0.0);
    bad_.assign(n_, 0);
#if SPMODE_HAVE_AVX512_PATH
    wide_ = simd::cpu_has_avx512();
#endif
    entropy_fallback_ = (options_.entropy_fallback || physics_.gspm_entropy_fallback) &&
                        physics_.eos == EosKind::adiabatic && physics_.gspm_order == 2;
    fallback_beta_ = options_.entropy_fallback_beta > 0.0 ? options_.entropy_fallback_beta
                                                          : physics_.gspm_entropy_fallback_beta;
    fallback_gated_ = fallback_beta_ > 0.0;
  }

  const StateLayout& layout() const override { return layout_; }
  double courant_dt() const override { return courant_dt_; }
  const std::string& last_error() const override { return error_; }
  const ParticleFields& fields() const override { return core_.fields(); }
  std::span<const double> masses() const override { return core_.masses(); }
  const GspmCounters& counters() const override { return counters_; }
  NeighbourWork neighbour_work() const override { return core_.neighbour_work(); }

  int evaluate(double /*t*/, const double* y, double* ydot) override {
    error_.clear();
    try {
      return evaluate_impl(y, ydot);
    } catch (const std::exception& e) {
      error_ = std::string("GSPM: ") + e.what();
      return 1;
    }
  }

 private:

  // The default induction (GspmInduction::automatic, docs/gspm.md §4): in 1D the split forms,
  // which keep B_x constant: split_conservative for isothermal runs (its cross-axis flux gives
  // the jump conditions; with an energy equation its frame-dependent magnetic energy change
  // drives u < 0 in Brio-Wu and RJ1a), split_conjugate for adiabatic ones (its force is
  // conjugate to it, so u takes no such term). 2D/3D: published (no multi-D runs were made
  // with the split forms).
  static GspmOptions resolved(GspmOptions o, const PhysicsOptions& physics) {
    if (o.induction == GspmInduction::automatic) {
      if (D != 1) o.induction = GspmInduction::published;
      else o.induction = physics.eos == EosKind::isothermal ? GspmInduction::split_conservative
                                                            : GspmInduction::split_conjugate;
    }
    return o;
  }
  bool conjugate_form() const {
    return options_.induction == GspmInduction::split_conjugate ||
           options_.induction == GspmInduction::split_conjugate_flux;
  }
  bool split_form() const {
    return options_.induction == GspmInduction::split || options_.induction == GspmInduction::split_conservative ||
           conjugate_form();
  }

  static sph::CoreOptions core_options(const GspmOptions& options, const GspmTestOptions& test) {
    sph::CoreOptions c;
    c.scheme = "GSPM";
    c.width = options.force_kernel == GspmForceKernel::sqrt2_h ? std::sqrt(2.0) : 1.0;
    c.order = ListOrder::ascending;  // solve_pairs finds the pairs b > a by binary search
    c.brute_force = test.brute_force_neighbours;
    return c;
  }

  std::span<const std::uint32_t> neighbours(std::size_t a) const { return core_.neighbours(a); }
  std::string where(std::size_t a) const { return core_.where(a); }
  const double* position(std::size_t a) const { return core_.particles()[a].x; }
  // dx = x_a - x_b at its minimum image; returns r^2.
  double separation(std::size_t a, std::size_t b, double* dx) const {
    return sph::separation(core_.min_image(), position(a), position(b), dx);
  }

  int evaluate_impl(const double* y, double* ydot) {
    const std::span<const double> x(y, n_ * D);
    if (int rc = core_.load(y, layout_, error_); rc != 0) return rc;
    core_.update_lists(x);
    counters_.threaded = core_.parallel();
    if (int rc = core_.density(x, error_); rc != 0) return rc;
    if (int rc = particle_state(y); rc != 0) return rc;
    index_pairs();
    select_support();
    if (physics_.gspm_order == 2 || interp_ == VolumeInterpolation::cubic) gradients();
    const int rc = force(ydot);
    counters_.neighbour_builds = core_.builds();
    return rc;
  }

  int particle_state(const double* y) {
    ParticleFields& fields = core_.fields();
    const double* bstate = y + layout_.offset(Block::magnetic);
    const double* u = layout_.has_energy ? y + layout_.offset(Block::energy) : nullptr;
    const bool adiabatic = physics_.eos == EosKind::adiabatic;
    const double* psi_over_ch = layout_.has_cleaning ? y + layout_.offset(Block::cleaning) : nullptr;
    psi_over_ch_ = psi_over_ch;
    const double cs2 = physics_.cs * physics_.cs, gamma = physics_.gamma;
    std::size_t first_bad = n_;
#pragma omp parallel for if (core_.parallel()) schedule(static) reduction(min : first_bad)
    for (std::size_t a = 0; a < n_; ++a) {
      Particle& P = part_[a];
      const sph::ParticleData& R = core_.particles()[a];
      const double rho = fields.rho[a];
      P.m = R.m;
      for (int k = 0; k < 3; ++k) P.q[q_vx + k] = R.v[k];
      P.h = fields.h[a];
      P.omega = fields.omega[a];
      P.q[q_rho] = rho;
      double pressure = cs2 * rho, c2 = cs2;
      if (adiabatic) {
        pressure = (gamma - 1.0) * rho * u[a];  // P = (gamma - 1) rho u
        c2 = gamma * (gamma - 1.0) * u[a];
        if (!(u[a] > 0.0 && std::isfinite(u[a]))) first_bad = std::min(first_bad, a);
      }
      double b2 = 0.0;
      for (int k = 0; k < 3; ++k) {
        P.q[q_bx + k] = rho * bstate[a * 3 + k];  // B = rho (B/rho)
        b2 += P.q[q_bx + k] * P.q[q_bx + k];
      }
      if (!std::isfinite(b2)) first_bad = std::min(first_bad, a);
      P.q[q_p] = pressure;
      P.cf = std::sqrt(c2 + b2 / rho);
      P.xi = xi_for(physics_, pressure, b2);
      P.s = 1.0 / (P.omega * rho * rho);
      if (psi_over_ch) {  // psi = c_h (psi/c_h), c_h = cleaning_speed * c_f
        P.psi = physics_.cleaning_speed * P.cf * psi_over_ch[a];
        if (!std::isfinite(P.psi)) first_bad = std::min(first_bad, a);
      }
      fields.pressure[a] = pressure;
    }
    if (first_bad < n_) {
      error_ = "GSPM: " + where(first_bad) +
               (adiabatic ? " has a non-positive or non-finite internal energy u, or a non-finite B or psi"
                          : " has a non-finite magnetic field or psi");
      return 1;
    }
    return 0;
  }

  // (grad q)_a = 1/(Omega_a rho_a) sum_b m_b (q_b - q_a) grad_a W_ab(h_a) for every q in Q,
  // stored per particle by dimension, grad_[(a D + d) kNumQ + i], so that the loops over
  // the quantities here and in pair_solution are straight vector loops.
  void gradients() {
#pragma omp parallel for if (core_.parallel()) schedule(static)
    for (std::size_t a = 0; a < n_; ++a) {
#if SPMODE_HAVE_AVX512_PATH
      if (wide_) {
        gradient_v4(a);
        continue;
      }
#endif
      gradient(a);
    }
  }
#if SPMODE_HAVE_AVX512_PATH
  SPMODE_TARGET_V4 void gradient_v4(std::size_t a) { gradient(a); }
#endif
  [[gnu::always_inline]] inline void gradient(std::size_t a) {
    const Particle& A = part_[a];
    double g[D][kNumQ] = {};
    // The pairs in the force support: W(h_a) vanishes on the others (it reaches
    // support h_a <= list_support_ max(h_a, h_b)), r = 0 adds nothing.
    const auto list = neighbours(a);
    for (const std::uint32_t j : in_support(a)) {
      const std::uint32_t b = list[j];
      const Particle& B = part_[b];
      double dx[D];
      const double r = std::sqrt(separation(a, b, dx));
      const double w = B.m * Kern::dWdr(r, A.h) / r;  // m_b dW/dr / r
      double dq[kNumQ];
      for (int i = 0; i < kNumQ; ++i) dq[i] = (B.q[i] - A.q[i]) * w;
      for (int d = 0; d < D; ++d)
        for (int i = 0; i < kNumQ; ++i) g[d][i] += dq[i] * dx[d];
    }
    const double s = 1.0 / (A.omega * A.q[q_rho]);
    double* out = grad_.data() + a * kNumQ * D;
    for (int d = 0; d < D; ++d)
      for (int i = 0; i < kNumQ; ++i) out[d * kNumQ + i] = g[d][i] * s;
  }

  // Orthonormal triad (n, t1, t2), n given (unit).
  static void triad(const Vec3& n, Vec3& t1, Vec3& t2) {
    const Vec3 ref = std::abs(n[0]) < 0.9 ? Vec3{1, 0, 0} : Vec3{0, 1, 0};
    const double rn = ref[0] * n[0] + ref[1] * n[1] + ref[2] * n[2];
    for (int k = 0; k < 3; ++k) t1[k] = ref[k] - rn * n[k];
    const double inv = 1.0 / std::sqrt(t1[0] * t1[0] + t1[1] * t1[1] + t1[2] * t1[2]);
    for (int k = 0; k < 3; ++k) t1[k] *= inv;
    t2 = {n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]};
  }

  static RiemannSide side(const double* q, const Vec3& n, const Vec3& t1, const Vec3& t2) {
    RiemannSide s;
    s.rho = q[q_rho];
    s.p = q[q_p];
    const double* v = q + q_vx;
    const double* b = q + q_bx;
    s.vn = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
    s.vt = {v[0] * t1[0] + v[1] * t1[1] + v[2] * t1[2], v[0] * t2[0] + v[1] * t2[1] + v[2] * t2[2]};
    s.bt = {b[0] * t1[0] + b[1] * t1[1] + b[2] * t1[2], b[0] * t2[0] + b[1] * t2[1] + b[2] * t2[2]};
    return s;
  }

  // Inutsuka (2002)'s shock switch: first order for a pair approaching faster than a third
  // of the smaller signal speed, 3 (v_a - v_b).n > min(c_a, c_b); the fast speed c_f
  // stands for the sound speed in MHD (docs/gspm.md §2).
  static bool shock_pair(const Particle& A, const Particle& B, const Vec3& n) {
    double approach = 0.0;
    for (int k = 0; k < 3; ++k) approach += (A.q[q_vx + k] - B.q[q_vx + k]) * n[k];
    return 3.0 * approach > std::min(A.cf, B.cf);
  }

  // The Riemann solution of the pair (a, b) with a on the left, in world components:
  // out[0..2] = (T.n)* (n = (r_b - r_a)/r), out[3..5] = v*. dx = x_a - x_b, r = |dx|.
  template <bool Wide>
  [[gnu::always_inline]] inline void pair_solution(const Particle& A, const Particle& B, const double* ga,
                                                   const double* gb, const double* dx, double r, double* out,
                                                   bool first_order = false) const {
    Vec3 n{0, 0, 0}, t1, t2;
    for (int d = 0; d < D; ++d) n[d] = -dx[d] / r;
    triad(n, t1, t2);
    // Left (a) and right (b) states at the pair midpoint.
    double qa[kNumQ], qb[kNumQ];
    const bool second =
        !first_order && physics_.gspm_order == 2 && !(options_.shock_switch && shock_pair(A, B, n));
    const bool iwin = options_.limiter == GspmLimiter::iwin;
    for (int i = 0; i < kNumQ; ++i) {
      qa[i] = A.q[i];
      qb[i] = B.q[i];
    }
    if (second) {
      // (grad q) . (r_b - r_a) = -(grad q) . dx at a and b, then the limited half slopes;
      // one loop per limiter, so that each is a straight loop over the quantities.
      double dq[kNumQ], da[kNumQ], db[kNumQ];
      for (int i = 0; i < kNumQ; ++i) {
        dq[i] = B.q[i] - A.q[i];
        da[i] = 0.0;
        db[i] = 0.0;
      }
      for (int d = 0; d < D; ++d)
        for (int i = 0; i < kNumQ; ++i) {
          da[i] -= ga[d * kNumQ + i] * dx[d];
          db[i] -= gb[d * kNumQ + i] * dx[d];
        }
      if (iwin) {
        for (int i = 0; i < kNumQ; ++i) {
          qa[i] += 0.5 * limited_slope_iwin(dq[i], da[i]);
          qb[i] -= 0.5 * limited_slope_iwin(dq[i], db[i]);
        }
      } else {
        for (int i = 0; i < kNumQ; ++i) {
          qa[i] += 0.5 * limited_slope(dq[i], da[i]);
          qb[i] -= 0.5 * limited_slope(dq[i], db[i]);
        }
      }
    }
    const RiemannSide L = side(qa, n, t1, t2), R = side(qb, n, t1, t2);
    double bn = 0.0;
    for (int k = 0; k < 3; ++k) bn += 0.5 * (A.q[q_bx + k] + B.q[q_bx + k]) * n[k];
#if SPMODE_HAVE_AVX512_PATH
    const RiemannStar star = Wide ? solve_mhd_riemann_v4(L, R, bn, riemann_) : solve_mhd_riemann(L, R, bn, riemann_);
#else
    const RiemannStar star = solve_mhd_riemann(L, R, bn, riemann_);
#endif
    const Vec3 tn = riemann_stress(star, bn, n, t1, t2);
    for (int k = 0; k < 3; ++k) {
      out[k] = tn[k];
      out[3 + k] = star.vn * n[k] + star.vt[0] * t1[k] + star.vt[1] * t2[k];
    }
  }

  bool in_force_support(const Particle& A, const Particle& B, double r2) const {
    const double reach = list_support_ * std::max(A.h, B.h);
    return r2 < reach * reach && r2 != 0.0;
  }

  // Where each list entry's pair solution lives, refreshed when the lists change (their
  // build count): first_[a] is the index in a's sorted list of its first neighbour b > a,
  // upper_offset_[a] the slot of that pair, and entry_slot_ the slot of every entry (for
  // b < a, the entry b -> a of b's list, found once by binary search).
  void index_pairs() {
    if (indexed_ && indexed_builds_ == core_.builds()) return;
    upper_offset_.resize(n_ + 1);
    entry_offset_.resize(n_ + 1);
    first_.resize(n_);
    upper_offset_[0] = entry_offset_[0] = 0;
    for (std::size_t a = 0; a < n_; ++a) {
      const auto list = neighbours(a);
      first_[a] = static_cast<std::size_t>(
          std::upper_bound(list.begin(), list.end(), static_cast<std::uint32_t>(a)) - list.begin());
      upper_offset_[a + 1] = upper_offset_[a] + (list.size() - first_[a]);
      entry_offset_[a + 1] = entry_offset_[a] + list.size();
    }
    entry_slot_.resize(entry_offset_[n_]);
    std::size_t asymmetric = n_;  // the first particle missing from a partner's list
#pragma omp parallel for if (core_.parallel()) schedule(static) reduction(min : asymmetric)
    for (std::size_t a = 0; a < n_; ++a) {
      const auto list = neighbours(a);
      std::size_t* slot = entry_slot_.data() + entry_offset_[a];
      for (std::size_t j = 0; j < list.size(); ++j) {
        const std::size_t b = list[j];
        if (j >= first_[a]) {
          slot[j] = upper_offset_[a] + (j - first_[a]);
          continue;
        }
        const auto other = neighbours(b);  // the lists are symmetric: a is in b's list
        const std::size_t k = static_cast<std::size_t>(
            std::lower_bound(other.begin(), other.end(), static_cast<std::uint32_t>(a)) - other.begin());
        if (k == other.size() || other[k] != a) asymmetric = std::min(asymmetric, a);
        slot[j] = upper_offset_[b] + (k - first_[b]);
      }
    }
    if (asymmetric < n_)
      throw std::logic_error("the neighbour lists are not symmetric: " + where(asymmetric) +
                             " is missing from a neighbour's list");
    if (pair_star_.size() < kSlot * (upper_offset_[n_] + 1)) pair_star_.resize(kSlot * (upper_offset_[n_] + 1));
    indexed_builds_ = core_.builds();
    indexed_ = true;
  }

  // Per particle, the positions j in its list of the pairs in the force support
  // (in_force_support), ascending, into support_ from entry_offset_[a]; support_lower_[a]
  // of them have j < first_[a] (b < a). Branch-free compaction.
  void select_support() {
    support_.resize(entry_offset_[n_]);
    support_count_.resize(n_);
    support_lower_.resize(n_);
#pragma omp parallel for if (core_.parallel()) schedule(static)
    for (std::size_t a = 0; a < n_; ++a) {
      const Particle& A = part_[a];
      const auto list = neighbours(a);
      std::uint32_t* kept = support_.data() + entry_offset_[a];
      std::size_t count = 0, lower = 0;
      for (std::size_t j = 0; j < list.size(); ++j) {
        double dx[D];
        const bool keep = in_force_support(A, part_[list[j]], separation(a, list[j], dx));
        kept[count] = static_cast<std::uint32_t>(j);
        count += keep;
        lower += keep & (j < first_[a]);
      }
      support_count_[a] = count;
      support_lower_[a] = lower;
    }
  }
  std::span<const std::uint32_t> in_support(std::size_t a) const {
    return {support_.data() + entry_offset_[a], support_count_[a]};
  }

  // One Riemann solve per unordered pair (a < b, a on the left), stored per list entry
  // b > a of a's sorted list with the pair's weight G_ab/m_b (symmetric in a, b); the
  // force loop reads both for both partners (index_pairs). Each pair's solution is
  // computed once, by one thread, so the gather loop stays bit-identical for any thread
  // count, and the pair stress is exactly antisymmetric.
  std::size_t solve_pairs() {
    const bool need_grad = physics_.gspm_order == 2 || interp_ == VolumeInterpolation::cubic;
    std::size_t solves = 0, first_bad = n_;
    pair_failure_index_ = n_;
#pragma omp parallel for if (core_.parallel()) schedule(dynamic, 64) reduction(min : first_bad) reduction(+ : solves)
    for (std::size_t a = 0; a < n_; ++a) {
      try {
#if SPMODE_HAVE_AVX512_PATH
        solves += wide_ ? solve_particle_v4(a, need_grad) : solve_particle<false>(a, need_grad);
        if (entropy_fallback_) wide_ ? entropy_fallback_v4(a) : entropy_fallback_portable(a);
#else
        solves += solve_particle<false>(a, need_grad);
        if (entropy_fallback_) entropy_fallback_portable(a);
#endif
      } catch (const std::exception& e) {  // bad reconstructed state
        first_bad = std::min(first_bad, a);
        bad_[a] = 5;
#pragma omp critical(gspm_pair_failure)
        if (a < pair_failure_index_) {  // keep the message of the particle that is reported
          pair_failure_index_ = a;
          pair_failure_ = e.what();
        }
      }
    }
    pair_failed_ = first_bad;
    return solves;
  }

  // Particle a's pairs b > a in the force support: their solutions and weights into
  // their slots; returns how many. Wide: the x86-64-v4 build of the same code.
  template <bool Wide>
  [[gnu::always_inline]] inline std::size_t solve_particle(std::size_t a, bool need_grad) {
    const Particle& A = part_[a];
    const double* ga = need_grad ? grad_.data() + a * kNumQ * D : nullptr;
    const auto list = neighbours(a);
    const auto upper = in_support(a).subspan(support_lower_[a]);  // the pairs b > a
    for (const std::uint32_t j : upper) {
      const std::uint32_t b = list[j];
      const Particle& B = part_[b];
      double* slot = slots() + kSlot * (upper_offset_[a] + (j - first_[a]));
      double dx[D];
      const double r = std::sqrt(separation(a, b, dx));
      const double* gb = need_grad ? grad_.data() + static_cast<std::size_t>(b) * kNumQ * D : nullptr;
      pair_solution<Wide>(A, B, ga, gb, dx, r, slot);
      Vec3 n{0, 0, 0};
      for (int d = 0; d < D; ++d) n[d] = -dx[d] / r;
      slot[6] = pair_weight(A, B, ga, gb, n, r);
    }
    return upper.size();
  }

  // GspmOptions::entropy_fallback, over particle a's pairs b > a once solve_particle has
  // stored them: where the second-order solution makes either partner's share of the
  // entropy rate negative, the first-order solution replaces it if its smaller share is
  // larger (docs/gspm.md §9). Out of line (portable and x86-64-v4 builds), so that the
  // pair solves compile as they do without the option.
  template <bool Wide>
  [[gnu::always_inline]] inline void entropy_fallback_particle(std::size_t a) {
    const Particle& A = part_[a];
    const auto list = neighbours(a);
    for (const std::uint32_t j : in_support(a).subspan(support_lower_[a])) {
      double dx[D];
      const double r = std::sqrt(separation(a, list[j], dx));
      entropy_fallback<Wide>(A, part_[list[j]], dx, r, slots() + kSlot * (upper_offset_[a] + (j - first_[a])));
    }
  }
  [[gnu::noinline]] void entropy_fallback_portable(std::size_t a) { entropy_fallback_particle<false>(a); }
#if SPMODE_HAVE_AVX512_PATH
  [[gnu::noinline]] SPMODE_TARGET_V4 void entropy_fallback_v4(std::size_t a) { entropy_fallback_particle<true>(a); }
#endif
  template <bool Wide>
  [[gnu::always_inline]] inline void entropy_fallback(const Particle& A, const Particle& B, const double* dx,
                                                      double r, double* slot) const {
    if (fallback_gated_ && !(low_beta(A) || low_beta(B))) return;
    const double second = pair_entropy_share(A, B, dx, r, slot);
    if (!(second < 0.0)) return;
    double first[kSlot];
    pair_solution<Wide>(A, B, nullptr, nullptr, dx, r, first, true);
    first[6] = slot[6];
    if (pair_entropy_share(A, B, dx, r, first) > second)
      for (int k = 0; k < 6; ++k) slot[k] = first[k];
  }

  // beta = 2P/B^2 below the fallback's gate (GspmOptions::entropy_fallback_beta).
  bool low_beta(const Particle& P) const {
    double b2 = 0.0;
    for (int k = 0; k < 3; ++k) b2 += P.q[q_bx + k] * P.q[q_bx + k];
    return 2.0 * P.q[q_p] < fallback_beta_ * b2;
  }

  // The smaller of the pair's two entropy-rate shares per unit partner mass,
  // sigma_a = (T.n)*.(v_a - v*) g - (|b_a|^2/2 + P_a/rho_a^2) drho_ab/dt - B_a.db_ab/dt
  // (the thermal rate of docs/gspm.md §5 less P_a/rho_a^2 drho_a/dt, this pair's terms;
  // db/dt the published induction's), and sigma_b with n -> -n. sol: (T.n)*, v*, g.
  double pair_entropy_share(const Particle& A, const Particle& B, const double* dx, double r,
                            const double* sol) const {
    double e[3] = {0, 0, 0};
    for (int d = 0; d < D; ++d) e[d] = dx[d] / r;
    double vabe = 0.0, bbar_e = 0.0;
    double work_a = 0.0, work_b = 0.0, ind_a = 0.0, ind_b = 0.0;
    for (int k = 0; k < 3; ++k) {
      vabe += (A.q[q_vx + k] - B.q[q_vx + k]) * e[k];
      bbar_e += 0.5 * (A.q[q_bx + k] + B.q[q_bx + k]) * e[k];
      work_a += sol[k] * (A.q[q_vx + k] - sol[3 + k]);
      work_b -= sol[k] * (B.q[q_vx + k] - sol[3 + k]);
      ind_a += A.q[q_bx + k] * (sol[3 + k] - A.q[q_vx + k]);
      ind_b += B.q[q_bx + k] * (sol[3 + k] - B.q[q_vx + k]);
    }
    auto share = [&](const Particle& P, double work, double ind, double bbar, double h) {
      double b2 = 0.0;
      for (int k = 0; k < 3; ++k) b2 += P.q[q_bx + k] * P.q[q_bx + k];
      const double rho = P.q[q_rho];
      const double rhodot = vabe * Kern::dWdr(r, h) / P.omega;  // per unit partner mass
      return (work - bbar * ind) * sol[6] - (0.5 * b2 + P.q[q_p]) / (rho * rho) * rhodot;
    };
    return std::min(share(A, work_a, ind_a, bbar_e, A.h), share(B, work_b, ind_b, -bbar_e, B.h));
  }
#if SPMODE_HAVE_AVX512_PATH
  SPMODE_TARGET_V4 std::size_t solve_particle_v4(std::size_t a, bool need_grad) {
    return solve_particle<true>(a, need_grad);
  }
#endif

  // G_ab/m_b = V2_ab(h_a)/Omega_a dW(r, s h_a) + V2_ab(h_b)/Omega_b dW(r, s h_b), V2
  // interpolated as physics.gspm_interpolation says; ga, gb: the particles' gradients.
  // Symmetric in a, b bit for bit (the sum commutes; V2's forms are even in va - vb, and
  // the cubic's in the swap of (dva, dvb, n)).
  [[gnu::always_inline]] inline double pair_weight(const Particle& A, const Particle& B, const double* ga,
                                                  const double* gb, const Vec3& n, double r) const {
    const double va = 1.0 / A.q[q_rho], vb = 1.0 / B.q[q_rho];
    double v2a, v2b;
    if (interp_ == VolumeInterpolation::point) {
      v2a = va * va;
      v2b = vb * vb;
    } else {
      double dva = 0.0, dvb = 0.0;  // dV/ds along n = -(grad rho).n / rho^2
      if (interp_ == VolumeInterpolation::cubic)
        for (int d = 0; d < D; ++d) {
          dva -= ga[d * kNumQ + q_rho] * n[d] * va * va;
          dvb -= gb[d * kNumQ + q_rho] * n[d] * vb * vb;
        }
      v2a = interpolated_v2(interp_, va, vb, dva, dvb, r, A.h);
      v2b = interpolated_v2(interp_, va, vb, dva, dvb, r, B.h);
    }
    const double oa = options_.force_omega ? A.omega : 1.0, ob = options_.force_omega ? B.omega : 1.0;
    return v2a / oa * Kern::dWdr(r, width_ * A.h) + v2b / ob * Kern::dWdr(r, width_ * B.h);
  }

  // The pair loop (gather form). Momentum, correction, induction, energy (header comment).
  int force(double* ydot) {
    PairForms forms;
    forms.adiabatic = layout_.has_energy;
    forms.published_induction = options_.induction == GspmInduction::published;
    forms.split_induction = split_form();
    forms.conservative_split = options_.induction == GspmInduction::split_conservative ||
                               options_.induction == GspmInduction::split_conjugate_flux;
    forms.conjugate_normal = conjugate_form();
    forms.low_beta_blend = options_.low_beta_blend;
    forms.cleaning = layout_.has_cleaning;
    counters_.riemann_solves = solve_pairs();
    if (pair_failed_ < n_) {
      error_ = "GSPM: the pair Riemann problem of " + where(pair_failed_) + " failed: " + pair_failure_;
      return 1;
    }
    double min_dt = std::numeric_limits<double>::infinity();
#pragma omp parallel for if (core_.parallel()) schedule(static) reduction(min : min_dt)
    for (std::size_t a = 0; a < n_; ++a) {
#if SPMODE_HAVE_AVX512_PATH
      const PairSums s = wide_ ? pair_sums_v4(a, forms) : pair_sums(a, forms);
#else
      const PairSums s = pair_sums(a, forms);
#endif
      finish(a, s, ydot);
      // Courant limit: the cleaning wave (c_h) too, where it outruns the signal speed
      const double v_limit = forms.cleaning ? std::max(s.vsig, physics_.cleaning_speed * part_[a].cf) : s.vsig;
      if (v_limit > 0.0) min_dt = std::min(min_dt, part_[a].h / v_limit);
    }
    courant_dt_ = min_dt;
    return 0;
  }

  // Particle a's sums over its pairs in the force support, from the stored solutions.
  [[gnu::always_inline]] inline PairSums pair_sums(std::size_t a, const PairForms& forms) {
    const Particle& A = part_[a];
    PairSums s;
    s.vsig = A.cf;
    const auto list = neighbours(a);
    const auto support = in_support(a);
    const std::size_t* slot = entry_slot_.data() + entry_offset_[a];
    for (std::size_t k = 0; k < support.size(); ++k) {
      const std::uint32_t j = support[k], b = list[j];
      const Particle& B = part_[b];
      double dx[D];
      const double r = std::sqrt(separation(a, b, dx));
      Vec3 e{0, 0, 0}, n{0, 0, 0};  // e = e_ab = (r_a - r_b)/r, n = -e
      for (int d = 0; d < D; ++d) { e[d] = dx[d] / r; n[d] = -e[d]; }
      // The pair's solution, solved with the lower index on the left: for b < a,
      // (T.n_ab)* = -(T.n_ba)* (the solver is mirror symmetric); v* and G/m_b as stored.
      const double* sol = slots() + kSlot * slot[j];
      if (k + kAhead < support.size()) __builtin_prefetch(slots() + kSlot * slot[support[k + kAhead]]);
      const double sign = j < first_[a] ? -1.0 : 1.0;
      const Vec3 tn{sign * sol[0], sign * sol[1], sign * sol[2]};  // (T.n)*, = -(T.e_ab)*
      const Vec3 vstar{sol[3], sol[4], sol[5]};
      const double G = B.m * sol[6];
      const double dwb = forms.cleaning || forms.conjugate_normal ? B.m * Kern::dWdr(r, B.h) : 0.0;
      add_pair_terms(A, B, e, n, tn, vstar, G, B.m * Kern::dWdr(r, A.h), dwb, forms, s);
    }
    return s;
  }
#if SPMODE_HAVE_AVX512_PATH
  SPMODE_TARGET_V4 PairSums pair_sums_v4(std::size_t a, const PairForms& forms) { return pair_sums(a, forms); }
#endif

  // Particle a's derivatives from its sums (header comment) and its div B, vsig.
  void finish(std::size_t a, const PairSums& s, double* ydot) {
    ParticleFields& fields = core_.fields();
    double* xdot = ydot;
    double* vdot = ydot + layout_.offset(Block::velocity);
    double* bdot = ydot + layout_.offset(Block::magnetic);
    double* udot = layout_.has_energy ? ydot + layout_.offset(Block::energy) : nullptr;
    const Particle& A = part_[a];
    for (int d = 0; d < D; ++d) xdot[a * D + d] = A.q[q_vx + d];
    const double xc = A.xi * s.corr;
    for (int k = 0; k < 3; ++k) {
      vdot[a * 3 + k] = s.acc[k] - xc * A.q[q_bx + k];
      // published: the sum itself; consistent variant: -1/(Omega rho^2) times the sum;
      // split forms: the sum across e and -1/(Omega rho^2) times the sum along it
      const double spm_weight = -1.0 / (A.omega * A.q[q_rho] * A.q[q_rho]);
      if (options_.induction == GspmInduction::published) bdot[a * 3 + k] = s.ind[k];
      else if (options_.induction == GspmInduction::consistent) bdot[a * 3 + k] = spm_weight * s.ind[k];
      else bdot[a * 3 + k] = s.ind[k] + spm_weight * s.ind_n[k];
    }
    if (udot) {
      // du_a/dt = work - d(B_a^2/2rho_a)/dt, d(rho b^2/2)/dt = (b^2/2) drho/dt + B.db/dt
      // (b = B/rho): the magnetic energy change of the induction equation, so that the
      // thermal energy takes up exactly what the pair work leaves (docs/gspm.md §5).
      // split_conjugate: the force's SPM part pays for the density's and the along-axis
      // induction's magnetic energy change by its work, so u takes the cross-axis one only.
      const double rho = A.q[q_rho];
      const bool conjugate = conjugate_form();
      double b2 = 0.0, bdb = 0.0;
      for (int k = 0; k < 3; ++k) {
        b2 += A.q[q_bx + k] * A.q[q_bx + k];
        bdb += A.q[q_bx + k] * (conjugate ? s.ind[k] : bdot[a * 3 + k]);
      }
      const double exact = conjugate ? s.heat - bdb : s.heat - 0.5 * b2 / (rho * rho) * s.krho / A.omega - bdb;
      // Former low-beta rule (option, off by default): below beta_exact the rate is
      // blended linearly into the gas-share p*v* rate (w = 0 at beta_gas); not conservative.
      double w = 1.0;
      if (options_.low_beta_blend) {
        const double beta = 2.0 * A.q[q_p] / std::max(b2, std::numeric_limits<double>::min());
        w = std::clamp((beta - kBetaGas) / (kBetaExact - kBetaGas), 0.0, 1.0);
      }
      udot[a] = w * exact + (1.0 - w) * s.heat_gas;
    }
    const double divb = -s.div / (A.omega * A.q[q_rho]);
    const double bmag = std::sqrt(A.q[q_bx] * A.q[q_bx] + A.q[q_by] * A.q[q_by] + A.q[q_bz] * A.q[q_bz]);
    fields.divb[a] = divb;
    fields.divb_err[a] = bmag > 0.0 ? A.h * std::abs(divb) / bmag : 0.0;
    fields.vsig[a] = s.vsig;
    if (layout_.has_cleaning) {
      // -grad psi in the induction, added after the energy equation took the induction's
      // magnetic energy change: the cleaning's exchange is with psi's own energy. Tricco,
      // Price & Bate (2016), as SPM (docs/spm.md, "Divergence cleaning"):
      // d(psi/c_h)/dt = -c_h div B - sigma c_h (psi/c_h)/h - (1/2)(psi/c_h) div v.
      for (int k = 0; k < 3; ++k) bdot[a * 3 + k] -= s.grad_psi[k];
      double* psidot = ydot + layout_.offset(Block::cleaning);
      const double ch = physics_.cleaning_speed * A.cf, phi = psi_over_ch_[a];
      const double divv = -s.krho / (A.omega * A.q[q_rho]);
      psidot[a] = -ch * divb - physics_.cleaning_decay * ch / A.h * phi - 0.5 * phi * divv;
    }
  }

  PhysicsOptions physics_;
  Core core_;  // particles, lists, density and h (src/sph/sph_core.hpp)
  StateLayout layout_;
  std::size_t n_ = 0;
  double width_, list_support_;  // the force kernel W(r, width h) and its support
  VolumeInterpolation interp_;
  GspmOptions options_;
  RiemannOptions riemann_;
  std::vector<Particle> part_;
  std::vector<double> grad_;
  std::vector<int> bad_;
  // The pair solutions and where each list entry finds its own (index_pairs). A slot is
  // one 64-byte cache line: (T.n)*, v*, G_ab/m_b (solve_pairs) and one unused double; the
  // force loop prefetches the slot kAhead entries on (those of b < a lie in b's range).
  static constexpr std::size_t kSlot = 8, kAhead = 8;
  double* slots() {
    const auto address = reinterpret_cast<std::uintptr_t>(pair_star_.data());
    return pair_star_.data() + ((64 - address % 64) % 64) / sizeof(double);  // the first aligned line
  }
  std::vector<std::size_t> upper_offset_;    // per particle: the slot of its first pair b > a
  std::vector<std::size_t> first_;           // per particle: its list's first entry b > a
  std::vector<std::size_t> entry_offset_;    // per particle: its first entry in entry_slot_
  std::vector<std::size_t> entry_slot_;      // per list entry: its pair's slot
  std::vector<double> pair_star_;
  std::size_t indexed_builds_ = 0;
  bool indexed_ = false;
  std::vector<std::uint32_t> support_;  // the pairs in the force support (select_support)
  std::vector<std::size_t> support_count_, support_lower_;
  const double* psi_over_ch_ = nullptr;  // the state's psi/c_h (cleaning only)
  bool entropy_fallback_ = false;  // options_.entropy_fallback with an energy equation
  double fallback_beta_ = 0.0;  // its beta gate (0: none)
  bool fallback_gated_ = false;
  bool wide_ = false;  // the x86-64-v4 builds of the pair passes (simd::cpu_has_avx512)
  std::size_t pair_failed_ = 0;
  std::size_t pair_failure_index_ = 0;
  std::string pair_failure_;  // the solver's message for the first failed particle
  double courant_dt_ = std::numeric_limits<double>::infinity();
  std::string error_;
  GspmCounters counters_;
};

}  // namespace spmode::gspm_detail
