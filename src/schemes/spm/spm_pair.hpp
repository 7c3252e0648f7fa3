#pragma once
// The inputs of SPM's pair loop (Spm::pair_sums in spm_impl.hpp, docs/spm.md): particle
// a's loop invariants and the coefficients of the dissipation. (The pair terms stay in the
// loop body: written as a function returning the terms, GCC vectorised the loop with other
// round-off.) Code units (mu0 = 1).

namespace spmode::spm_detail {

// Particle a: loop invariants of its pair loop.
struct PairSelf {
  double hinv, cf, p, rho, alpha_b;  // 1/h, fast speed, P + B^2/2, rho, resistivity strength
  double v[3], B[3];
  double norm;  // sigma h_a^-(D+1): dW/dr(h_a) = norm f'(q_a)
  double s;     // 1 / (Omega_a rho_a^2)
};

// The scheme's switches and coefficients of the dissipation.
struct PairCoefficients {
  double alpha_v, beta_v;
  double visc_on;    // the 1/2 of q = (1/2) rho v_sig w, or 0 (viscosity off)
  double resist_on;  // 1 or 0
};

}  // namespace spmode::spm_detail
