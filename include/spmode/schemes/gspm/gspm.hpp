#pragma once
// Godunov SPM (GSPM; Iwasaki & Inutsuka 2011, Inutsuka 2002; docs/method.md §3, docs/gspm.md).
//
// Density by summation with W(h) (fixed h, or variable h with Omega as in SPM). For each
// pair (a, b) a 1D MHD Riemann problem is solved along the pair axis (riemann.hpp) with
// a on the left and b on the right (normal n = (r_b - r_a)/|r_ab| = -e_ab), from first-
// order (particle values) or second-order (midpoint states, GspmOptions::limiter, first
// order where the shock switch fires) states. With the force weight (Inutsuka 2002)
// G_ab = V2_ab(h_a)/Omega_a dW(r, s h_a)/dr + V2_ab(h_b)/Omega_b dW(r, s h_b)/dr, s = 1 and
// Omega by default: the weight consistent with the W(h) summation density for any kernel;
// Inutsuka's s = sqrt(2) without Omega (GspmOptions::force_kernel, force_omega) is
// consistent only for the Gaussian kernel, whose self-convolution it is (docs/gspm.md §3):
//
//   dv_a/dt      = sum_b m_b (T.e_ab)*_ab G_ab  -  xi_a B_a sum_b m_b (Bbar_ab.e_ab) G_ab
//   d(B_a/rho_a)/dt = sum_b m_b (Bbar_ab.e_ab) (v*_ab - v_a) G_ab      (published, 2D/3D default)
//                 or SPM's -1/(Omega_a rho_a^2) sum_b m_b w_ab (B_a.e_ab) dW(r, h_a)/dr,
//                 w_ab = (v_a - v_b) + [2 (vbar_ab - v*_ab)]_t        (consistent variant)
//                 or the split forms (GspmInduction, docs/gspm.md §4; the 1D defaults), whose
//                 along-axis part is SPM's with W(h_a), so that B_x stays constant in 1D;
//                 split_conjugate (1D adiabatic default) also takes the force's along-axis
//                 magnetic stress with SPM's operator and the energy equation of §5 with it
//   du_a/dt      = sum_b m_b (T.n)*_ab . (v_a - v*_ab) G_ab - d(B_a^2/2rho_a)/dt   (adiabatic)
//                 (the work of the interface stress relative to v_a, minus the magnetic
//                 energy change (|b|^2/2) drho/dt + B.d(B/rho)/dt of the induction above:
//                 E = sum m (v^2/2 + u + B^2/2rho) is conserved per RHS at xi = 0, the pair
//                 flux (T.e_ab)*.v* G_ab being antisymmetric; docs/gspm.md §5)
//
// GspmOptions::entropy_fallback (case key physics.gspm_entropy_fallback, off by default):
// a pair's first-order solution where its second order gives a partner a negative share of
// the entropy rate u_dot - P/rho^2 rho_dot and the first order a larger one (docs/gspm.md §9).
//
// (T.e_ab)* = -(T.n)* from riemann_stress, v* = v_n* n + v_t*, Bbar = (B_a + B_b)/2, and
// V2_ab the interpolated squared specific volume (point, linear, cubic: PhysicsOptions::
// gspm_interpolation). Only the B/rho induction form is offered (setup error otherwise).
// The artificial viscosity/resistivity keys of PhysicsOptions are ignored: the Riemann
// solver is the dissipation (so one case file can switch physics.scheme spm <-> gspm).
// Divergence cleaning (physics.cleaning) adds SPM's psi equation and -grad psi operator;
// the energy equation leaves the -grad psi exchange to psi's energy (docs/gspm.md §5).
//
// OpenMP over particles in gather form (each particle writes only its own outputs):
// bit-identical results for any thread count. Neighbour lists with a skin (NeighbourList).
#include <cstddef>
#include <memory>
#include <string>

#include "spmode/core/rhs.hpp"
#include "spmode/core/scheme.hpp"

namespace spmode {

enum class GspmForceKernel {
  sqrt2_h,  // W(r, sqrt(2) h): the convolution of two W(h) (exact for a Gaussian), Inutsuka 2002
  h,        // W(r, h): the density kernel itself (default)
};

// The induction equation (docs/gspm.md §4).
enum class GspmInduction {
  published,   // Iwasaki & Inutsuka (2011): d(B_a/rho_a)/dt = sum_b m_b (Bbar_ab.e_ab)(v*_ab - v_a) g_ab,
               // the force's weight g_ab (kernel W(s h), V^2): one operator for force and induction
  consistent,  // SPM's B/rho operator with W(h_a), transverse velocity upwinded (former default)
  split,       // published for the part of v* - v_a across the pair axis, SPM's W(h_a) operator
               // for the part along it: B_n/rho then follows the summation density (1D: B_x const)
  split_conservative,  // split, the cross-axis part without its -v_a term: the Godunov flux
                       // sum_b m_b B_n v*_t g_ab, antisymmetric in the pair, so the transverse
                       // magnetic flux sum m B_t/rho is conserved (correct jump conditions)
  split_conjugate,  // split, and the force's along-axis magnetic stress -B^2/2 + (B.e)^2 by SPM's
                    // operator dW(h_a)/(Omega_a rho_a^2) + dW(h_b)/(Omega_b rho_b^2), conjugate to the
                    // along-axis induction (its work is that term's magnetic energy change), the
                    // Riemann stress less that part with g_ab; u takes only the cross-axis term's
                    // magnetic energy change, which is Galilean invariant (docs/gspm.md §4, §5)
  split_conjugate_flux,  // split_conjugate with split_conservative's cross-axis flux: its magnetic
                         // energy change is frame dependent and drives u < 0 (RJ1a, Brio-Wu; §4)
  automatic,   // 1D: split_conjugate (adiabatic) or split_conservative (isothermal); else
               // published (docs/gspm.md §4)
};

// The slope limiter of the second-order reconstruction (docs/gspm.md §2).
enum class GspmLimiter {
  iwin,     // Iwasaki & Inutsuka (2011), MC-like: sgn min(2|dq|, |dg|, 2|2dg - dq|) (published)
  minmod3,  // minmod(dq, dg, 2dg - dq) (former default, more diffusive)
};

struct GspmOptions {
  GspmForceKernel force_kernel = GspmForceKernel::h;  // the choice: docs/gspm.md §3
  GspmInduction induction = GspmInduction::automatic;
  GspmLimiter limiter = GspmLimiter::iwin;
  // Inutsuka (2002)'s shock switch: a pair whose normal approach speed exceeds 1/3 of the
  // smaller fast speed is solved from first-order states (docs/gspm.md §2).
  bool shock_switch = true;
  // The grad-h factor 1/Omega_a of the W(h) summation density in the force weight. With
  // force_kernel = h it makes the force's divergence the density's own (default); Inutsuka
  // (2002) has none with W(sqrt2 h) (published: sqrt2_h and false; former: sqrt2_h and true).
  bool force_omega = true;
  // The former low-beta rule: below beta = 0.1 blend the total-energy thermal rate into a
  // gas-only p*v* rate (not conservative; docs/gspm.md §5). Off: E is conserved at xi = 0.
  bool low_beta_blend = false;
  // Adiabatic, second order: a positivity-preserving fallback. Where a pair's second-order
  // solution gives either partner a negative share of the entropy rate u_dot - P/rho^2
  // rho_dot, the first-order solution replaces it if the smaller share is then larger
  // (docs/gspm.md §9; the case key physics.gspm_entropy_fallback). Off: the published form.
  bool entropy_fallback = false;
  // Its gate: if > 0, only pairs where either partner has beta = 2P/B^2 below this; 0: every
  // pair (0 here defers to the case key physics.gspm_entropy_fallback_beta).
  double entropy_fallback_beta = 0.0;
};

// Counters of the last evaluate(), for benchmarks and diagnostics.
struct GspmCounters {
  std::size_t riemann_solves = 0;    // pair solves: one per unordered pair in the force support
  std::size_t neighbour_builds = 0;  // list builds so far
  bool threaded = false;             // the passes ran in OpenMP regions (enough work for it)
};

class GspmRhs : public RightHandSide {
 public:
  virtual const GspmCounters& counters() const = 0;
};

// Throws std::invalid_argument for a bad setup (validate_setup, plus GSPM's own keys:
// gspm_order must be 1 or 2, gspm_interpolation point|linear|cubic, induction b_over_rho).
std::unique_ptr<GspmRhs> make_gspm(const SchemeSetup& setup, const GspmOptions& options = {});

// The factory entry for make_rhs (scheme.hpp): make_gspm with the default options.
std::unique_ptr<RightHandSide> make_gspm_rhs(const SchemeSetup& setup);

// V^2_ab: the squared specific volume V = 1/rho interpolated along the pair axis and
// averaged over the product of two kernels of width h (Inutsuka 2002; Gaussian moments,
// variance h^2/4 about the pair midpoint). va, vb: V at a and b; dva, dvb: dV/ds along
// n = (r_b - r_a)/r at a and b (cubic only); r = |r_ab|.
//   point : va^2 (the a-side term; the b-side term uses vb^2)
//   linear: D^2 + C^2 h^2/4,  C = (vb - va)/r, D = (va + vb)/2
//   cubic : Hermite cubic V(s) = D + C s + B s^2 + A s^3 through (va, dva), (vb, dvb) at
//           s = -r/2, +r/2; E[V^2] = D^2 + (C^2 + 2BD) s2 + 3(B^2 + 2AC) s2^2 + 15 A^2 s2^3,
//           s2 = h^2/4 (always >= 0: the mean of a square).
enum class VolumeInterpolation { point, linear, cubic };
VolumeInterpolation volume_interpolation_from_name(const std::string& name);  // throws
double interpolated_v2(VolumeInterpolation kind, double va, double vb, double dva, double dvb,
                       double r, double h);

}  // namespace spmode
