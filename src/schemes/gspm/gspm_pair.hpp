#pragma once
// GSPM's pair terms (include/spmode/schemes/gspm/gspm.hpp, docs/gspm.md §2, §4, §5): what
// one neighbour b adds to particle a's sums, given the pair's Riemann solution (T.n)*,
// v* and its weight G_ab, as one function of the pair's geometry and the two particles.
#include <algorithm>
#include <array>

namespace spmode::gspm_detail {

using Vec3 = std::array<double, 3>;

// Quantities reconstructed at the pair midpoint (second order), in this order.
enum Q : int { q_rho = 0, q_vx, q_vy, q_vz, q_bx, q_by, q_bz, q_p, kNumQ };

// A particle's state for the pair solves (its position: the core's record).
struct Particle {
  double q[kNumQ] = {};     // rho, v, B (physical field), gas pressure
  double m = 0;             // mass
  double h = 0, omega = 1;  // smoothing length, grad-h term
  double cf = 0;            // fast speed sqrt(c^2 + B^2/rho)
  double xi = 0;            // BOT correction strength
  double psi = 0;           // cleaning field psi = c_h (psi/c_h) (0 without cleaning)
  double s = 0;             // 1/(Omega rho^2), the weight of cleaning and of split_conjugate's SPM force
};

// Particle a's sums over its pairs.
struct PairSums {
  double acc[3] = {0, 0, 0};  // sum m_b (T.e_ab)* G_ab
  double ind[3] = {0, 0, 0};  // the induction sum (published or consistent form; split: its transverse part)
  double ind_n[3] = {0, 0, 0};  // split induction: sum m_b ((v_a - v_b).e)(B_a.e) dW(r, h_a)/dr e
  double corr = 0.0;          // sum m_b (Bbar_ab.e_ab) G_ab
  double heat = 0.0;          // sum m_b (T.n)*.(v_a - v*) G_ab (split_conjugate: of the remainder stress)
  double heat_gas = 0.0;      // the low-beta fallback's gas-share work
  double div = 0.0;           // sum m_b (B_a - B_b).e_ab dW(r, h_a)/dr
  double krho = 0.0;          // sum m_b v_ab.e_ab dW(r, h_a)/dr  (= Omega_a drho_a/dt)
  double grad_psi[3] = {0, 0, 0};  // sum m_b (psi_a G_a + psi_b G_b) e_ab = (grad psi)_a/rho_a
  double vsig = 0.0;
};

// The former low-beta fallback (GspmOptions::low_beta_blend): the gas share of the star
// pressure does the p*v* work, P*_gas = P_t* Pbar/Pbar_t with P_t* = -(T.n)*.n + B_n^2/2.
inline double gas_share_work(const Particle& A, const Particle& B, const Vec3& e, const Vec3& n, const Vec3& tn,
                             const Vec3& vstar) {
  double work_n = 0.0, ptstar = 0.0, bn = 0.0, ban = 0.0, bbn = 0.0, ba2 = 0.0, bb2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    work_n += (A.q[q_vx + k] - vstar[k]) * e[k];
    ptstar -= tn[k] * n[k];
    bn += 0.5 * (A.q[q_bx + k] + B.q[q_bx + k]) * n[k];
    ban += A.q[q_bx + k] * n[k];
    bbn += B.q[q_bx + k] * n[k];
    ba2 += A.q[q_bx + k] * A.q[q_bx + k];
    bb2 += B.q[q_bx + k] * B.q[q_bx + k];
  }
  ptstar += 0.5 * bn * bn;
  const double bta2 = ba2 - ban * ban, btb2 = bb2 - bbn * bbn;
  const double pg = 0.5 * (A.q[q_p] + B.q[q_p]);
  return ptstar * pg / (pg + 0.25 * (bta2 + btb2)) * work_n;
}

// Which forms the pair terms take (GspmOptions, docs/gspm.md §4, §5).
struct PairForms {
  bool adiabatic = false;
  bool published_induction = true;
  bool split_induction = false;     // split or split_conservative (published_induction is false then)
  bool conservative_split = false;  // split_conservative: no -v_a term across e
  bool conjugate_normal = false;    // split_conjugate(_flux): the along-axis magnetic stress by SPM's operator
  bool low_beta_blend = false;
  bool cleaning = false;  // divergence cleaning: the grad psi sum
};

// GspmInduction::split_conjugate (docs/gspm.md §4, §5): the along-axis magnetic stress
// mu = -|B|^2/2 + (B.e)^2 of each partner by SPM's operator, conjugate to the split
// induction's along-axis term and the summation density (SPM's energy identity,
// docs/spm.md), and the Riemann stress less the pair mean of mu with G: force
// sum_b [(mu_a s_a dwa + mu_b s_b dwb) e - mubar e G], thermal work of the remainder only
// (Gspm::finish subtracts the cross-axis induction's magnetic energy change alone).
inline void add_conjugate_normal(const Particle& A, const Particle& B, const Vec3& e, const Vec3& vstar, double G,
                                 double dwa, double dwb, bool adiabatic, PairSums& s) {
  double b2a = 0.0, b2b = 0.0, bea = 0.0, beb = 0.0, we = 0.0;
  for (int k = 0; k < 3; ++k) {
    b2a += A.q[q_bx + k] * A.q[q_bx + k];
    b2b += B.q[q_bx + k] * B.q[q_bx + k];
    bea += A.q[q_bx + k] * e[k];
    beb += B.q[q_bx + k] * e[k];
    we += (vstar[k] - A.q[q_vx + k]) * e[k];
  }
  const double mua = bea * bea - 0.5 * b2a, mub = beb * beb - 0.5 * b2b, mubar = 0.5 * (mua + mub);
  const double f = mua * A.s * dwa + mub * B.s * dwb - mubar * G;
  for (int k = 0; k < 3; ++k) s.acc[k] += f * e[k];
  if (adiabatic) s.heat -= mubar * we * G;
}

// The pair (a, b): e = e_ab = (r_a - r_b)/r, n = -e; its Riemann solution tn = (T.n)*,
// vstar = v*; G = G_ab; dwa = m_b dW(r, h_a)/dr, dwb = m_b dW(r, h_b)/dr (the density
// kernel; dwb is used with cleaning and split_conjugate only). Adds to s.
[[gnu::always_inline]] inline void add_pair_terms(const Particle& A, const Particle& B, const Vec3& e, const Vec3& n,
                                                  const Vec3& tn, const Vec3& vstar, double G, double dwa, double dwb,
                                                  const PairForms& forms, PairSums& s) {
  // momentum: (T.e_ab)* G, and the correction's Bbar.e_ab G
  double bbar_e = 0.0;
  for (int k = 0; k < 3; ++k) bbar_e += 0.5 * (A.q[q_bx + k] + B.q[q_bx + k]) * e[k];
  for (int k = 0; k < 3; ++k) s.acc[k] -= tn[k] * G;
  if (forms.published_induction) {
    // Iwasaki & Inutsuka (2011): d(B_a/rho_a)/dt = sum_b m_b B_n (v* - v_a) G with the
    // force's weight; B_n = Bbar.e_ab (the Riemann problem's continuous normal field) and
    // e_ab = (r_a - r_b)/r, so that with v* ~ (v_a + v_b)/2 it is (B.grad) v / rho.
    for (int k = 0; k < 3; ++k) s.ind[k] += bbar_e * (vstar[k] - A.q[q_vx + k]) * G;
  } else if (forms.split_induction) {
    // The split forms (docs/gspm.md §4). Across e: the published term with w = v* - v_a,
    // or (conservative) the Godunov flux with w = v*, whose pair term is antisymmetric.
    // Along e: SPM's operator with the density kernel,
    // -1/(Omega_a rho_a^2) m_b ((v_a - v_b).e)(B_a.e) dW(r, h_a)/dr e, the term that makes
    // B_n/rho follow the summation density (Gspm::finish applies the factor).
    double w[3], we = 0.0, dve = 0.0, bae = 0.0;
    for (int k = 0; k < 3; ++k) {
      w[k] = forms.conservative_split ? vstar[k] : vstar[k] - A.q[q_vx + k];
      we += w[k] * e[k];
      dve += (A.q[q_vx + k] - B.q[q_vx + k]) * e[k];
      bae += A.q[q_bx + k] * e[k];
    }
    for (int k = 0; k < 3; ++k) {
      s.ind[k] += bbar_e * (w[k] - we * e[k]) * G;
      s.ind_n[k] += dve * bae * dwa * e[k];
    }
  } else {
    // The consistent variant (docs/gspm.md §4): SPM's B/rho operator with the density
    // kernel W(h_a), the pair velocity difference v_a - v_b upwinded by the Riemann solution
    // in its transverse part only: w = (v_a - v_b) + [2 (vbar - v*)]_t. The normal part
    // stays v_a - v_b, so B_n/rho follows the summation density exactly.
    double c[3], ce = 0.0, bae = 0.0;
    for (int k = 0; k < 3; ++k) {
      c[k] = A.q[q_vx + k] + B.q[q_vx + k] - 2.0 * vstar[k];
      ce += c[k] * e[k];
      bae += A.q[q_bx + k] * e[k];
    }
    for (int k = 0; k < 3; ++k) s.ind[k] += (A.q[q_vx + k] - B.q[q_vx + k] + c[k] - ce * e[k]) * bae * dwa;
  }
  s.corr += bbar_e * G;
  if (forms.conjugate_normal) add_conjugate_normal(A, B, e, vstar, G, dwa, dwb, forms.adiabatic, s);
  if (forms.adiabatic) {
    // Work of the interface stress on the interface velocity, relative to v_a
    // (docs/gspm.md §5): (T.e_ab)* . (v* - v_a) G = (T.n)* . (v_a - v*) G. The
    // total-energy flux (T.e_ab)*.v* G is antisymmetric in the pair, so
    // sum m (v^2/2 + u + B^2/2rho) is conserved once the magnetic energy change
    // is subtracted (Gspm::finish).
    double work = 0.0;
    for (int k = 0; k < 3; ++k) work += tn[k] * (A.q[q_vx + k] - vstar[k]);
    s.heat += work * G;
    if (forms.low_beta_blend) s.heat_gas += gas_share_work(A, B, e, n, tn, vstar) * G;
  }
  // diagnostics: div B with the density kernel, signal speed
  double dbe = 0.0, vabe = 0.0;
  for (int k = 0; k < 3; ++k) {
    dbe += (A.q[q_bx + k] - B.q[q_bx + k]) * e[k];
    vabe += (A.q[q_vx + k] - B.q[q_vx + k]) * e[k];
  }
  s.div += dbe * dwa;
  s.krho += vabe * dwa;
  if (forms.cleaning) {
    // Tricco & Price (2012), as SPM: the symmetric grad psi operator, conjugate to the
    // difference div B above (s.div), so that the hyperbolic part conserves energy.
    const double gp = A.psi * A.s * dwa + B.psi * B.s * dwb;
    for (int k = 0; k < 3; ++k) s.grad_psi[k] += gp * e[k];
  }
  s.vsig = std::max(s.vsig, std::max(A.cf, B.cf) + std::max(0.0, -vabe));
}

}  // namespace spmode::gspm_detail
