#pragma once
// The tests' cheapest run: a 1D standing slow wave along B (32 particles, beta = 0.5,
// xi = 1/2, four outputs to t = 0.4) with the integrator and extra [integrator] lines given.
#include <string>

namespace spmode_test {

inline std::string wave_case(const std::string& method, const std::string& extra = "") {
  return R"(
[scene]
dim = 1
box_min = [0.0]
box_max = [1.0]
n = 32
t_end = 0.4
ic = "wave"
[scene.wave]
mode = "slow"
kx_index = 2
amplitude = 1e-3
standing = true
[physics]
beta = 0.5
xi = 0.5
[integrator]
method = ")" + method + "\"\n" + extra + R"(
[output]
count = 4
)";
}

}  // namespace spmode_test
