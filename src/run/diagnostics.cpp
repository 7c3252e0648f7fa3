#include "spmode/run/diagnostics.hpp"

#include <algorithm>
#include <cmath>

namespace spmode {

std::array<double, 3> magnetic_field(const StateLayout& layout, const PhysicsOptions& physics,
                                     std::span<const double> y, std::span<const double> rho,
                                     std::size_t a) {
  const double* b = y.data() + layout.offset(Block::magnetic) + 3 * a;
  const double scale = physics.induction == Induction::b_over_rho ? rho[a] : 1.0;
  return {b[0] * scale, b[1] * scale, b[2] * scale};
}

GlobalDiagnostics compute_diagnostics(const StateLayout& layout, const PhysicsOptions& physics,
                                      std::span<const double> y, std::span<const double> masses,
                                      const ParticleFields& fields, const DiagnosticsReduction* over) {
  const double* v = y.data() + layout.offset(Block::velocity);
  const double* u = layout.has_energy ? y.data() + layout.offset(Block::energy) : nullptr;
  const double* psi = layout.has_cleaning ? y.data() + layout.offset(Block::cleaning) : nullptr;
  // h|div B|/|B| is summed over the magnetised particles only: where |B| is below
  // kUnmagnetised of the largest |B| (a field that small is a numerical tail, e.g. the
  // exponentially small field GSPM diffuses out of a current loop), the ratio measures
  // nothing and would swamp the mean; such particles count as 0, as |B| = 0 ones do.
  constexpr double kUnmagnetised = 1e-10;
  double b2_max = 0;
  for (std::size_t a = 0; a < layout.n; ++a) {
    const auto b = magnetic_field(layout, physics, y, fields.rho, a);
    b2_max = std::max(b2_max, b[0] * b[0] + b[1] * b[1] + b[2] * b[2]);
  }
  if (over) over->max_over_ranks({&b2_max, 1});  // the largest |B| of all particles
  const double b2_floor = kUnmagnetised * kUnmagnetised * b2_max;
  // The sums: kinetic, thermal, magnetic, cleaning, momentum (3), v^2 per component (3),
  // h|div B|/|B|, the particle count; the maxima: |v|, h|div B|/|B|.
  enum { kin, therm, mag, clean, mom, v2 = mom + 3, divb = v2 + 3, count, num_sums };
  double sums[num_sums] = {};
  double maxima[2] = {};
  for (std::size_t a = 0; a < layout.n; ++a) {
    const double m = masses[a], rho = fields.rho[a];
    const double v2a = v[3 * a] * v[3 * a] + v[3 * a + 1] * v[3 * a + 1] + v[3 * a + 2] * v[3 * a + 2];
    sums[kin] += 0.5 * m * v2a;
    maxima[0] = std::max(maxima[0], std::sqrt(v2a));
    for (int k = 0; k < 3; ++k) {
      sums[mom + k] += m * v[3 * a + k];
      sums[v2 + k] += v[3 * a + k] * v[3 * a + k];
    }
    // Isothermal: the thermal part of E = sum m (v^2/2 + c^2 ln rho + B^2/(2 rho)), docs/method.md §2.
    sums[therm] += u ? m * u[a] : m * physics.cs * physics.cs * std::log(rho);
    const auto b = magnetic_field(layout, physics, y, fields.rho, a);
    const double b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2];
    sums[mag] += 0.5 * m * b2 / rho;
    if (psi) sums[clean] += 0.5 * m * psi[a] * psi[a] / rho;  // psi holds psi/c_h
    if (!fields.divb_err.empty() && b2 > b2_floor) {
      sums[divb] += fields.divb_err[a];
      maxima[1] = std::max(maxima[1], fields.divb_err[a]);
    }
  }
  sums[count] = static_cast<double>(layout.n);  // exact below 2^53 particles
  if (over) {
    over->sum_over_ranks(sums);
    over->max_over_ranks(maxima);
  }
  GlobalDiagnostics d;
  d.kinetic = sums[kin];
  d.thermal = sums[therm];
  d.magnetic = sums[mag];
  d.cleaning = sums[clean];
  for (int k = 0; k < 3; ++k) d.momentum[k] = sums[mom + k];
  d.vmax = maxima[0];
  d.divb_err_max = maxima[1];
  if (sums[count] > 0) {
    d.divb_err_mean = sums[divb] / sums[count];
    for (int k = 0; k < 3; ++k) d.vrms[k] = std::sqrt(sums[v2 + k] / sums[count]);
  }
  return d;
}

}  // namespace spmode
