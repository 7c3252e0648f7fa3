#pragma once
// SPM's pair terms (docs/spm.md: momentum, correction, induction, energy, artificial
// dissipation): what one neighbour b adds to particle a's sums, as one function of the
// pair's geometry and the two particles' data. The force loop (spm_impl.hpp) inlines it
// into an `omp simd` loop, fed either from the neighbour records (portable) or from
// columns gathered by AVX-512 (the same function: a layer in front of it, not a copy).
// Code units (mu0 = 1); G^a_ab = grad_a W(r_ab, h_a) = dW/dr(h_a) e_ab, e_ab = (x_a - x_b)/r.
#include <algorithm>

namespace spmode::spm_detail {

// Particle a: loop invariants of its pair loop.
struct PairSelf {
  double hinv, cf, p, rho, alpha_b;  // 1/h, fast speed, P + B^2/2, rho, resistivity strength
  double v[3], B[3];
  double norm;  // sigma h_a^-(D+1): dW/dr(h_a) = norm f'(q_a)
  double s;     // 1 / (Omega_a rho_a^2)
};

// Neighbour b: what the pair terms read of it.
struct PairOther {
  double hinv, m;
  double mg;  // m_b sigma h_b^-(D+1) / (Omega_b rho_b^2): m_b dW/dr(h_b)/(Omega_b rho_b^2) = mg f'(q_b)
  double p, cf;
  double v[3], B[3];
  double rho, alpha_b;
};

// The scheme's switches and coefficients of the dissipation.
struct PairCoefficients {
  double alpha_v, beta_v;
  double visc_on;    // the 1/2 of q = (1/2) rho v_sig w, or 0 (viscosity off)
  double resist_on;  // 1 or 0
};

// dx = x_a - x_b (first D used), r^2, r and 1/r (0 for coincident particles: grad W(0) = 0).
struct PairGeometry {
  double dx[3];
  double r2, r, rinv;
};

// What one pair adds. The force loop adds each term to its own sum, in this order (the
// terms of dv/dt and du/dt come in two parts: isotropic, then magnetic or resistive).
struct PairTerms {
  bool inside;       // r < support max(h_a, h_b)
  double vsig;       // v_sig,ab inside the support, 0 outside
  double vgrad;      // m_b v_ab . G^a_ab  (sum: Omega_a drho_a/dt)
  double iso[3];     // -m_b (P_a + q_a)/(Omega_a rho_a^2) G^a_ab - m_b (P_b + q_b)/(Omega_b rho_b^2) G^b_ab
  double heat_visc;  // m_b q_a/(Omega_a rho_a^2) v_ab . G^a_ab
  double mag[3];     // m_b [B_a (B_a.G^a_ab)/(Omega_a rho_a^2) + B_b (B_b.G^b_ab)/(Omega_b rho_b^2)]
  double corr;       // m_b [B_a.G^a_ab/(Omega_a rho_a^2) + B_b.G^b_ab/(Omega_b rho_b^2)]  (D_a)
  double ind[3];     // m_b v_ab (B_a.G^a_ab)
  double div;        // m_b (B_a - B_b).G^a_ab
  double res[3];     // K_ab (B_a - B_b)
  double heat_res;   // (1/2) K_ab |B_a - B_b|^2  (subtracted: K_ab <= 0)
};

// The pair terms of a and b (docs/spm.md). Mag: B != 0 somewhere; Diss: viscosity, or
// resistivity with B. Terms of a switch that is off are left unset.
template <class Kern, int D, bool Mag, bool Diss>
[[gnu::always_inline]] inline PairTerms spm_pair(const PairSelf& a, const PairOther& b, const PairGeometry& g,
                                                 const PairCoefficients& c) {
  constexpr double support2 = Kern::support * Kern::support;
  PairTerms t{};
  const double hinv_min = std::min(a.hinv, b.hinv);
  t.inside = g.r2 * (hinv_min * hinv_min) < support2;
  const double e0 = g.dx[0] * g.rinv;
  const double e1 = D > 1 ? g.dx[1] * g.rinv : 0.0;
  const double e2 = D > 2 ? g.dx[2] * g.rinv : 0.0;
  const double dfa = Kern::df(g.r * a.hinv), dfb = Kern::df(g.r * b.hinv);
  const double fa = b.m * a.norm * dfa;  // m_b dW/dr(h_a)
  const double ga = fa * a.s;            // m_b dW/dr(h_a) / (Omega_a rho_a^2)
  const double gb = b.mg * dfb;          // m_b dW/dr(h_b) / (Omega_b rho_b^2)
  const double vab0 = a.v[0] - b.v[0], vab1 = a.v[1] - b.v[1], vab2 = a.v[2] - b.v[2];
  double vdote = vab0 * e0;
  if constexpr (D > 1) vdote += vab1 * e1;
  if constexpr (D > 2) vdote += vab2 * e2;
  t.vgrad = vdote * fa;
  // signal speed: max(c_f,a, c_f,b) + w_ab, w_ab = max(0, -v_ab.e_ab)
  const double approach = std::max(0.0, -vdote);
  const double vsig_ab = std::max(a.cf, b.cf) + approach;
  t.vsig = t.inside ? vsig_ab : 0.0;

  // momentum, isotropic stress -(P + B^2/2) I, plus the viscous pressure q of approaching pairs
  double pe = -(a.p * ga + b.p * gb);
  if constexpr (Diss) {
    // q = (1/2) rho v_sig w, v_sig = alpha c_f + beta w (visc_on = 1/2 or 0: a factor, not a
    // branch, so the loop stays vectorisable)
    const double qa = c.visc_on * a.rho * (c.alpha_v * a.cf + c.beta_v * approach) * approach;
    const double qb = c.visc_on * b.rho * (c.alpha_v * b.cf + c.beta_v * approach) * approach;
    pe -= qa * ga + qb * gb;
    t.heat_visc = qa * ga * vdote;
  }
  t.iso[0] = pe * e0;
  t.iso[1] = D > 1 ? pe * e1 : 0.0;
  t.iso[2] = D > 2 ? pe * e2 : 0.0;

  if constexpr (Mag) {
    double bae = a.B[0] * e0, bbe = b.B[0] * e0;
    if constexpr (D > 1) {
      bae += a.B[1] * e1;
      bbe += b.B[1] * e1;
    }
    if constexpr (D > 2) {
      bae += a.B[2] * e2;
      bbe += b.B[2] * e2;
    }
    // momentum, B B^T part of the stress; and the correction's symmetric div B / rho
    const double ta = bae * ga, tb = bbe * gb;
    for (int k = 0; k < 3; ++k) t.mag[k] = a.B[k] * ta + b.B[k] * tb;
    t.corr = ta + tb;
    // induction: v_ab (B_a.G^a_ab); the difference-operator div B
    const double bf = bae * fa;
    t.ind[0] = vab0 * bf;
    t.ind[1] = vab1 * bf;
    t.ind[2] = vab2 * bf;
    t.div = (bae - bbe) * fa;
    if constexpr (Diss) {
      // resistivity (resist_on = 1 or 0: a factor, not a branch):
      // K_ab = (1/2) alpha_ab v_sig,ab m_b [dW_a/(Omega_a rho_a^2) + dW_b/(Omega_b rho_b^2)],
      // alpha_ab = (alpha_a + alpha_b)/2, v_sig,ab = (c_f,a + c_f,b)/2
      const double kab = c.resist_on * 0.125 * (a.alpha_b + b.alpha_b) * (a.cf + b.cf) * (ga + gb);
      const double bab0 = a.B[0] - b.B[0], bab1 = a.B[1] - b.B[1], bab2 = a.B[2] - b.B[2];
      t.res[0] = kab * bab0;
      t.res[1] = kab * bab1;
      t.res[2] = kab * bab2;
      t.heat_res = 0.5 * kab * (bab0 * bab0 + bab1 * bab1 + bab2 * bab2);
    }
  }
  return t;
}

}  // namespace spmode::spm_detail
