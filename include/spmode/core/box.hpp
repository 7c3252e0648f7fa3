#pragma once
// The simulation box: an axis-aligned [lo, hi) in D dimensions, each dimension either
// periodic (positions wrap, separations take their minimum image) or open.
//
// Positions in the state are unwrapped (state.hpp); only separations and the neighbour
// search look at them modulo the box.
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace spmode {

template <int D>
struct Box {
  static_assert(D >= 1 && D <= 3, "Box: dimension must be 1, 2 or 3");

  std::array<double, D> lo{}, hi{};
  std::array<bool, D> periodic{};

  double length(int d) const { return hi[d] - lo[d]; }

  double volume() const {
    double v = 1.0;
    for (int d = 0; d < D; ++d) v *= length(d);
    return v;
  }

  // dx = x_a - x_b  ->  its minimum image in periodic dimensions, in place:
  // dx - L round(dx / L), so |dx_d| <= L_d / 2. Open dimensions are left as they are.
  // (The rounding is skipped when |dx| <= L/2 already, where it is zero: this is the hot
  // path of the pair filter and nearbyint is a library call.)
  void min_image(double* dx) const {
    for (int d = 0; d < D; ++d) {
      if (!periodic[d]) continue;
      const double L = length(d);
      const double half = 0.5 * L;
      if (dx[d] > half || dx[d] < -half) dx[d] -= L * std::nearbyint(dx[d] / L);
    }
  }

  // x into [lo, hi) in a periodic dimension, identity in an open one. The two guards
  // catch round-off at the faces (x a hair below lo would otherwise land on hi).
  double wrap(double x, int d) const {
    if (!periodic[d]) return x;
    const double L = length(d);
    double w = x - L * std::floor((x - lo[d]) / L);
    if (w < lo[d]) w += L;
    if (w >= hi[d]) w = lo[d];
    return w;
  }

  // Throws std::invalid_argument naming the dimension if the box is not a proper box.
  void validate() const {
    for (int d = 0; d < D; ++d) {
      if (!std::isfinite(lo[d]) || !std::isfinite(hi[d]) || !(hi[d] > lo[d]))
        throw std::invalid_argument("Box: dimension " + std::to_string(d) +
                                    " needs finite lo < hi, got lo = " + std::to_string(lo[d]) +
                                    ", hi = " + std::to_string(hi[d]));
    }
  }
};

}  // namespace spmode
