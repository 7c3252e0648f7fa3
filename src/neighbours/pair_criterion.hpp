#pragma once
// The pair criterion of neighbours.hpp, the one definition that the cell list, the k-d
// tree and the brute-force twin all apply (so their lists agree bit for bit):
//   b is a neighbour of a  <=>  |r_ab| < support * max(h_a, h_b) + skin,
// r_ab at its minimum image (box.hpp). Private to src/neighbours/.
#include <algorithm>

#include "spmode/core/box.hpp"

namespace spmode::detail {

// |r_ab|^2 at the minimum image, from the positions as given (unwrapped is fine).
template <int D>
double separation_sq(const Box<D>& box, const double* xa, const double* xb) {
  double dx[D];
  for (int d = 0; d < D; ++d) dx[d] = xa[d] - xb[d];
  box.min_image(dx);
  double r2 = 0.0;
  for (int d = 0; d < D; ++d) r2 += dx[d] * dx[d];
  return r2;
}

// The pair criterion |r_ab| < support * max(h_a, h_b) + skin.
template <int D>
inline bool is_pair(const Box<D>& box, const double* xa, const double* xb, double ha, double hb,
                    double support, double skin) {
  const double range = support * std::max(ha, hb) + skin;
  return separation_sq<D>(box, xa, xb) < range * range;
}

}  // namespace spmode::detail
