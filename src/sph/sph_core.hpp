#pragma once
// The loops below are `omp simd` loops, which GCC vectorises with selects for their
// comparisons under -fno-trapping-math (CMakeLists.txt). (The AVX-512 functions contract
// a*b + c into FMAs, GCC's default where the target has FMA: their results differ from the
// portable loops' by round-off, and are deterministic.)
// The particle core under both schemes (SPM, GSPM): loading of the state, the neighbour
// list (or its brute-force twin) with its skin and h-driven rebuilds, per-thread scratch,
// and the summation density with fixed h or variable h (h and rho solved jointly, with
// the grad-h term Omega). Equations: docs/spm.md (density, variable h).
#include <omp.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <span>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/simd_dispatch.hpp"
#include "spmode/core/box.hpp"
#include "spmode/core/scheme.hpp"
#include "spmode/kernels/kernels.hpp"
#include "spmode/neighbours/neighbours.hpp"
#include "sph/min_image.hpp"
#include "sph/parallel_threshold.hpp"
#include "sph/particle_data.hpp"

namespace spmode::sph {

// How a scheme uses the core.
struct CoreOptions {
  std::string scheme = "SPM";  // names the scheme in error messages
  // The lists hold the pairs within width * support * max(h_a, h_b) + skin (GSPM's force
  // kernel W(r, sqrt(2) h) reaches further than the density's W(r, h)).
  double width = 1.0;
  // Ascending: the sums' order follows from the state alone (docs/spm.md, determinism),
  // and GSPM finds the pairs b > a by binary search. (as_found: the search's order.)
  ListOrder order = ListOrder::ascending;
  bool brute_force = false;               // tests: O(N^2) lists on every evaluation
  bool portable = false;                  // tests: the portable loops on an AVX-512 CPU
  // How many list hops from the active particles (SchemeSetup::active) the scheme reads
  // densities: the density, h and the scheme's per-particle passes are computed only for
  // the particles within that many hops (SPM: 1, the neighbours its force sums read; 2
  // with the resistivity switch, whose |grad B| reads its neighbours' B = (B/rho) rho).
  // -1: every particle (GSPM, which computes all of them).
  int density_reach = -1;
};

// What the density passes did in the last evaluation.
struct CoreCounters {
  std::size_t density_passes = 0;  // neighbour sums per particle summed over particles
  int h_rebuild_redos = 0;         // h iterations redone after an h-driven list rebuild
  bool threaded = false;           // the passes ran in OpenMP regions (enough work for it)
};

#if SPMODE_HAVE_AVX512_PATH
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
    const __mmask8 live = simd::lanes_left(n - j);
    const __m256i off = _mm256_slli_epi32(_mm256_maskz_loadu_epi32(live, nb + j), 4);
    __m512d dx[3];
    const __m512d r2 = min_image_avx512<D>(base, off, live, xa, period, half, dx);
    _mm512_store_pd(r + j, _mm512_maskz_sqrt_pd(0xFF, r2));
    _mm512_store_pd(m + j, _mm512_mask_i32gather_pd(zero, live, off, base + offsetof(ParticleData, m) / 8, 8));
  }
}

// Packs the entries of (r, m) with r hinv < support to the front, in order, 8 at a time
// with vcompress (in place: each block's stores end inside the block already read);
// returns their count. Columns 64-byte aligned and padded (writes up to 8 past the count).
SPMODE_TARGET_V4 inline std::size_t inside_support_avx512(double* r, double* m, std::size_t n, double hinv,
                                                          double support) {
  const __m512d limit = _mm512_set1_pd(support), scale = _mm512_set1_pd(hinv);
  std::size_t count = 0;
  for (std::size_t j = 0; j < n; j += 8) {
    const __mmask8 live = simd::lanes_left(n - j);
    const __m512d rj = _mm512_load_pd(r + j), mj = _mm512_load_pd(m + j);
    const __mmask8 keep = _mm512_mask_cmp_pd_mask(live, _mm512_mul_pd(rj, scale), limit, _CMP_LT_OQ);
    _mm512_storeu_pd(r + count, _mm512_maskz_compress_pd(keep, rj));
    _mm512_storeu_pd(m + count, _mm512_maskz_compress_pd(keep, mj));
    count += static_cast<std::size_t>(__builtin_popcount(keep));
  }
  return count;
}
#endif

template <KernelKind K, int D>
class SphCore {
 public:
  using Kern = Kernel<K, D>;
  static constexpr double kSupport = Kern::support;

  SphCore(const SchemeSetup& setup, const CoreOptions& options)
      : physics_(setup.physics),
        box_(box_of<D>(setup)),
        masses_(setup.masses),
        scheme_(options.scheme),
        width_(options.width),
        list_support_(width_ * kSupport),
        skin_(setup.skin_fraction * list_support_ * mean_h0(setup)),
        list_(box_, list_support_, skin_),
        brute_(options.brute_force),
        n_(setup.masses.size()),
        density_reach_(setup.active.empty() ? -1 : options.density_reach),
        active_(setup.active),
        min_image_(MinImage<D>::of(box_)) {
    list_.set_order(options.order);
#if SPMODE_HAVE_AVX512_PATH
    // The gathers address records by 32-bit offsets index * 16 doubles: n < 2^27.
    wide_ = !options.portable && simd::cpu_has_avx512() && n_ < (std::size_t{1} << 27);
#endif
    const double h_max = *std::max_element(setup.h0.begin(), setup.h0.end());
    for (int d = 0; d < D; ++d)
      if (box_.periodic[d] && !(box_.length(d) > 2.0 * (list_support_ * h_max + skin_)))
        throw std::invalid_argument(
            scheme_ + ": periodic box length " + std::to_string(box_.length(d)) + " in dimension " +
            std::to_string(d) + " must exceed 2 (support * max h0 + skin) = " +
            std::to_string(2.0 * (list_support_ * h_max + skin_)) + " (h0 too large for the box)");
    pd_.resize(n_);
    status_.assign(n_, 0);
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

  // ---- what the schemes read -----------------------------------------------------
  std::size_t size() const { return n_; }
  const Box<D>& box() const { return box_; }
  const MinImage<D>& min_image() const { return min_image_; }
  std::span<const double> masses() const { return masses_; }
  ParticleFields& fields() { return fields_; }
  const ParticleFields& fields() const { return fields_; }
  std::vector<ParticleData>& particles() { return pd_; }
  const std::vector<ParticleData>& particles() const { return pd_; }
  const CoreCounters& counters() const { return counters_; }
  bool parallel() const { return parallel_; }
  PairScratch& scratch(int thread) { return scratch_[static_cast<std::size_t>(thread)]; }

  std::span<const std::uint32_t> neighbours(std::size_t a) const {
    if (brute_) return {brute_lists_[a].data(), brute_lists_[a].size()};
    return list_.of(a);
  }
  // Directed list entries, and list builds so far.
  std::size_t listed_pairs() const {
    if (!brute_) return list_.total_pairs();
    std::size_t listed = 0;
    for (const auto& l : brute_lists_) listed += l.size();
    return listed;
  }
  std::size_t builds() const { return brute_ ? brute_builds_ : list_.rebuild_count(); }
  NeighbourWork neighbour_work() const {
    return brute_ ? NeighbourWork{brute_builds_, 0.0} : NeighbourWork{list_.rebuild_count(), list_.total_build_seconds()};
  }
  // Seconds of the last build's binning or tree construction (0 for brute force).
  double last_binning_seconds() const { return brute_ ? 0.0 : list_.last_timings().tree_seconds; }

#if SPMODE_HAVE_AVX512_PATH
  // The AVX-512 loops for the particles with at least this many listed neighbours: the
  // vector path costs ~200 cycles per particle more (horizontal sums, masks, calls),
  // which short lists do not win back (1D pulse, ~6 listed: +45 % CPU with it; 2D, ~24:
  // -18 %). The path then depends only on the list, so results stay the same for any
  // thread count.
  static constexpr std::size_t kWideMinList = 12;
  bool use_wide(std::size_t a) const { return wide_ && neighbours(a).size() >= kWideMinList; }
#endif

  std::string where(std::size_t a) const {
    std::ostringstream os;
    os.precision(10);
    os << "particle " << a << " at x = (";
    for (int d = 0; d < D; ++d) os << (d ? ", " : "") << pd_[a].x[d];
    os << "), h = " << fields_.h[a];
    return os.str();
  }

  // Whether particle a is within `hops` list hops of an active particle (always true
  // without a reach: every particle is computed). density_needed: within the reach.
  bool within_reach(std::size_t a, int hops) const { return hops_.empty() || hops_[a] <= hops; }
  bool density_needed(std::size_t a) const { return within_reach(a, density_reach_); }

  // ---- the evaluation's first steps ----------------------------------------------
  // Wrapped positions, velocities and masses into the records; rejects non-finite input
  // (message naming the first bad particle into `error`, returns 1).
  int load(const double* y, const StateLayout& layout, std::string& error) {
    const double* x = y;
    const double* v = y + layout.offset(Block::velocity);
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
      error = scheme_ + ": non-finite position or velocity of particle " + std::to_string(first_bad);
      return 1;
    }
    return 0;
  }

  // The neighbour lists for positions x and the current (or last) h: rebuilt where the
  // skin is used up (brute force: always). Then whether the passes run on threads.
  void update_lists(std::span<const double> x) {
    if (brute_) {
      build_brute(x);
    } else if (list_.update(x, fields_.h) && !physics_.fixed_h) {
      h_built_ = fields_.h;
    }
    mark_reach();
    counters_.h_rebuild_redos = 0;
    counters_.density_passes = 0;
    parallel_ = detail::enough_work_for_threads(n_, brute_, brute_lists_, list_);
    counters_.threaded = parallel_;
  }

  // The lists rebuilt now, at x and the current h, whatever the skin says.
  void rebuild_lists(std::span<const double> x) {
    if (brute_) {
      build_brute(x);
    } else {
      list_.build(x, fields_.h);
      if (!physics_.fixed_h) h_built_ = fields_.h;
    }
    mark_reach();
  }

  // Variable h: the lists rebuilt if some h, set from outside since the density pass (an
  // MPI rank's ghosts' h from their owners), outgrew them. Returns whether they were.
  bool cover_new_h(std::span<const double> x) {
    if (physics_.fixed_h || !list_is_stale(x)) return false;
    rebuild_lists(x);
    return true;
  }

  // Scratch for the pair passes: one per thread, as long as the longest list. Resized
  // only after a list build (or a change of the thread count), so evaluate() does not
  // allocate.
  void size_scratch() {
    const std::size_t builds_now = builds();
    const std::size_t threads = static_cast<std::size_t>(std::max(1, omp_get_max_threads()));
    if (builds_now == scratch_builds_ && scratch_.size() >= threads) return;
    std::size_t longest = 0;
    for (std::size_t a = 0; a < n_; ++a) longest = std::max(longest, neighbours(a).size());
    if (scratch_.size() < threads) scratch_.resize(threads);
    for (PairScratch& s : scratch_)
      if (s.capacity() < longest || s.base == nullptr) s.resize(longest);
    scratch_builds_ = builds_now;
  }

  // rho (and h, Omega) of every particle: fixed h, or variable h (rebuilding the lists
  // where h outgrows them). Returns 0, or 1 with the message in `error`.
  int density(std::span<const double> x, std::string& error) {
    if (physics_.fixed_h) {
      density_fixed_h();
      return 0;
    }
    return density_variable_h(x, error);
  }

 private:
  void build_brute(std::span<const double> x) {
    brute_lists_ = brute_force_neighbours<D>(box_, x, fields_.h, list_support_, skin_);
    if (!physics_.fixed_h) h_built_ = fields_.h;
    ++brute_builds_;
  }

  // hops_: each particle's list hops from the nearest active particle (0 for the active
  // ones, kFar beyond the reach), after each list build: the lists hold every pair within
  // support max(h_a, h_b) (+ skin), so every particle whose data a sum of a particle
  // within k hops reads is within k + 1. Nothing without a reach.
  void mark_reach() {
    if (density_reach_ < 0 || reach_builds_ == builds()) return;
    constexpr unsigned char kFar = 255;
    hops_.assign(n_, kFar);
    for (std::size_t a = 0; a < n_; ++a)
      if (active_[a]) hops_[a] = 0;
    for (int level = 1; level <= density_reach_; ++level)
      for (std::size_t a = 0; a < n_; ++a) {
        if (hops_[a] != level - 1) continue;
        for (std::uint32_t b : neighbours(a)) hops_[b] = std::min<unsigned char>(hops_[b], static_cast<unsigned char>(level));
      }
    reach_builds_ = builds();
  }

  // rho_a = sum_b m_b W(r_ab, h_a), self term included; h fixed, Omega = 1.
  // Branch-free over the listed neighbours: f(q) = 0 beyond the support.
  void density_fixed_h() {
    size_scratch();
#pragma omp parallel for schedule(static) if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      if (!density_needed(a)) continue;  // beyond the reach: no sum reads it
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
    counters_.density_passes = hops_.empty() ? n_ : counted_within_reach();
  }

  std::size_t counted_within_reach() const {
    std::size_t k = 0;
    for (std::size_t a = 0; a < n_; ++a) k += density_needed(a) ? 1 : 0;
    return k;
  }

  // sum_b m_b f(r_ab / h_a), self term included (portable: an SSE2 simd loop).
  double density_sum(std::size_t a, double hinv) const {
    const ParticleData* const pd = pd_.data();
    const ParticleData& A = pd[a];
    const MinImage<D> mi = min_image_;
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
    // Only the pairs inside the support, in list order: the 8-wide sum's lanes then hold
    // the same terms whatever else the list holds (pairs in the skin depend on where it
    // was built), so rho is a function of the state alone.
    const std::size_t kept = inside_support_avx512(r, m, count, hinv, kSupport);
    double sum = pd_[a].m * Kern::f(0.0);
#pragma omp simd reduction(+ : sum)
    for (std::size_t j = 0; j < kept; ++j) sum += m[j] * Kern::f(r[j] * hinv);
    return sum;
  }
#endif

  // r_ab = |x_a - x_b| (minimum image) and m_b of a's listed neighbours into r, m.
  void distances(std::size_t a, double* r, double* m) const {
    const ParticleData& A = pd_[a];
    const MinImage<D> mi = min_image_;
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

  // One particle's h and rho (docs/spm.md, variable h): Newton on
  // f(h) = rho_sum(h) - m hfact^D / h^D with a bracket [lo, hi] kept from the signs of f
  // (bisection when Newton leaves it), and once converged one polish step and sum.
  // Omega_a = 1 + h_a/(D rho_a) sum_b m_b dW/dh. Returns the status (0 ok, 1 no
  // convergence, 2 Omega <= 0, 3 h beyond the box limit, 4 list too short) and adds the
  // neighbour sums it made to `passes`.
  int solve_h(std::size_t a, double h_limit, std::size_t& passes) {
    const ParticleData& A = pd_[a];
    const int max_it = physics_.h_max_iterations;
    const double tol = physics_.h_tolerance;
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
    // The list covers this particle's neighbours up to about width h_built + skin/support;
    // past that the sums would miss particles, so stop and ask for a wider list (status 4).
    const double h_cover = width_ * h_built_[a] + skin_ / kSupport;
    int status = 1;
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
    return status;
  }

  // One pass of solve_h over the particles. Returns 0, 1 (recoverable, message naming the
  // first particle that failed) or 2 (some h outgrew the list: rebuild and redo).
  int solve_h_pass(std::string& error) {
    double h_limit = std::numeric_limits<double>::infinity();  // min-image validity
    for (int d = 0; d < D; ++d)
      if (box_.periodic[d])  // the list needs L > 2 (support h + skin); keep clear of round-off
        h_limit = std::min(h_limit, (1.0 - 1e-9) * (min_image_.half[d] - skin_) / list_support_);
    std::size_t first_bad = n_, passes = 0;
    int any_short = 0;
    size_scratch();  // after a list rebuild: room for the longest list
#pragma omp parallel for schedule(static) reduction(min : first_bad) reduction(+ : passes) \
    reduction(| : any_short) if (parallel_)
    for (std::size_t a = 0; a < n_; ++a) {
      const int status = density_needed(a) ? solve_h(a, h_limit, passes) : 0;  // beyond the reach: kept h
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
      error = scheme_ + " variable h: " + where(a) + ", rho = " + std::to_string(fields_.rho[a]) +
              ": the h-rho iteration " + why;
      return 1;
    }
    return any_short ? 2 : 0;
  }

  // Did some h grow past what the list covers (skin rule (S) of neighbours.hpp)?
  bool list_is_stale(std::span<const double> x) const {
    if (!brute_) return list_.needs_rebuild(x, fields_.h);
    double dh = 0.0;  // brute force: built at these very positions, only h matters
    for (std::size_t a = 0; a < n_; ++a) dh = std::max(dh, fields_.h[a] - h_built_[a]);
    return list_support_ * dh > skin_;
  }

  int density_variable_h(std::span<const double> x, std::string& error) {
    constexpr int kMaxRedo = 12;
    for (int redo = 0;; ++redo) {
      const int rc = solve_h_pass(error);
      if (rc == 1) return rc;
      if (rc == 0 && !list_is_stale(x)) return 0;
      if (redo == kMaxRedo) {
        std::size_t a = 0;
        while (a + 1 < n_ && status_[a] != 4) ++a;
        error = scheme_ + " variable h: " + where(a) + ": h keeps growing, neighbour list still too short after " +
                std::to_string(kMaxRedo) + " rebuilds";
        return 1;
      }
      rebuild_lists(x);  // (variable h: h_built_ follows)
      ++counters_.h_rebuild_redos;
    }
  }

  // ---- data ----------------------------------------------------------------------
  PhysicsOptions physics_;
  Box<D> box_;
  std::vector<double> masses_;
  std::string scheme_;
  double width_, list_support_, skin_;
  NeighbourList<D> list_;
  bool brute_;
  std::size_t n_;
  int density_reach_;                  // CoreOptions::density_reach; -1 without active flags
  std::vector<unsigned char> active_;  // SchemeSetup::active
  std::vector<unsigned char> hops_;    // list hops from the active particles (mark_reach)
  std::size_t reach_builds_ = std::numeric_limits<std::size_t>::max();  // builds() at mark_reach
  MinImage<D> min_image_;
  std::vector<std::vector<std::uint32_t>> brute_lists_;
  std::size_t brute_builds_ = 0;
  std::vector<double> h_built_;  // h at the last list build (variable h only)
  double hfact_pow_d_ = 1.0;
  std::vector<ParticleData> pd_;
  std::vector<PairScratch> scratch_;  // per thread (size_scratch)
  std::size_t scratch_builds_ = 0;    // list builds when scratch_ was last sized
  std::vector<int> status_;           // solve_h's status per particle
  ParticleFields fields_;
  bool parallel_ = false;  // run the passes on OpenMP threads (update_lists)
#if SPMODE_HAVE_AVX512_PATH
  bool wide_ = false;  // the AVX-512 loops (the CPU has them, not opted out)
#endif
  CoreCounters counters_;
};

}  // namespace spmode::sph
