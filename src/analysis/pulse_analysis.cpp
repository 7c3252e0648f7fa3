#include "spmode/analysis/pulse_analysis.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>

namespace spmode {

PulseMeasurement measure_pulse(const std::vector<double>& x, const std::vector<double>& vx,
                               double t, double c, double amplitude, double width,
                               double box_lo, double box_hi) {
  const double len = box_hi - box_lo;
  auto v0 = [&](double s) {  // the initial pulse, periodic over the box (nearest images)
    double sum = 0;
    for (int image = -2; image <= 2; ++image) {
      const double q = (s + image * len) / width;
      sum += amplitude * std::exp(-q * q);
    }
    return sum;
  };
  PulseMeasurement m;
  std::vector<std::size_t> order(x.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](auto a, auto b) { return x[a] < x[b]; });
  // The profile v_x(x): particles at the same x (a lattice plane of a planar pulse in 2D
  // or 3D, equal to round-off) are one point with their mean v_x, so that the parabola
  // below never divides by a zero spacing.
  std::vector<double> px, pv;
  const double same = 1e-9 * len;
  for (std::size_t i = 0; i < order.size();) {
    std::size_t j = i;
    double sum = 0;
    while (j < order.size() && x[order[j]] - x[order[i]] <= same) sum += vx[order[j++]];
    px.push_back(x[order[i]]);
    pv.push_back(sum / static_cast<double>(j - i));
    i = j;
  }
  // The right-moving peak: the largest v_x with x > 0 (the pulse starts at 0).
  std::size_t best = px.size();
  for (std::size_t i = 0; i < px.size(); ++i)
    if (px[i] > 0 && (best == px.size() || pv[i] > pv[best])) best = i;
  if (best < px.size()) {
    m.peak_position = px[best];
    m.peak_amplitude = pv[best];
    if (best > 0 && best + 1 < px.size()) {  // parabola through the max and its neighbours
      const double x0 = px[best - 1], x1 = px[best], x2 = px[best + 1];
      const double y0 = pv[best - 1], y1 = pv[best], y2 = pv[best + 1];
      const double d1 = (y1 - y0) / (x1 - x0), d2 = (y2 - y1) / (x2 - x1);
      const double curv = (d2 - d1) / (x2 - x0);  // half the second derivative
      if (curv < 0) {
        const double xp = 0.5 * (x0 + x1) - d1 / (2 * curv);
        m.peak_position = xp;
        m.peak_amplitude = y0 + d1 * (xp - x0) + curv * (xp - x0) * (xp - x1);  // Newton form
      }
    }
  }
  m.peak_speed = t > 0 ? m.peak_position / t : 0.0;
  double err = 0, norm = 0;
  for (std::size_t a = 0; a < x.size(); ++a) {
    const double exact = 0.5 * (v0(x[a] - c * t) + v0(x[a] + c * t));
    err += std::abs(vx[a] - exact);
    norm += std::abs(exact);
  }
  m.l1_error = x.empty() ? 0 : err / static_cast<double>(x.size());
  m.l1_relative = norm > 0 ? err / norm : 0;
  return m;
}

}  // namespace spmode
