// SPM: run-time dispatch on the kernel to the instantiations in src/spm_<kernel>.cpp,
// and the xi policies (METHOD.md §2).
#include "schemes/spm/spm_rhs.hpp"

#include <stdexcept>
#include <string>

namespace spmode {

namespace spm_detail {
// Defined in src/schemes/spm/spm_impl.hpp, instantiated once per kernel in src/spm_<kernel>.cpp.
template <KernelKind K>
std::unique_ptr<SpmRhs> make_spm_kernel(const SchemeSetup& setup, const SpmOptions& options);
}  // namespace spm_detail

std::unique_ptr<SpmRhs> make_spm(const SchemeSetup& setup, const SpmOptions& options) {
  validate_setup(setup);
  using spm_detail::make_spm_kernel;
  switch (setup.physics.kernel) {
    case KernelKind::cubic: return make_spm_kernel<KernelKind::cubic>(setup, options);
    case KernelKind::quintic: return make_spm_kernel<KernelKind::quintic>(setup, options);
    case KernelKind::gaussian: return make_spm_kernel<KernelKind::gaussian>(setup, options);
    case KernelKind::wendland2: return make_spm_kernel<KernelKind::wendland2>(setup, options);
    case KernelKind::wendland4: return make_spm_kernel<KernelKind::wendland4>(setup, options);
  }
  throw std::invalid_argument("SPM: unknown kernel value " +
                              std::to_string(static_cast<int>(setup.physics.kernel)));
}

double xi_for(const PhysicsOptions& physics, double pressure, double b_squared) {
  if (physics.xi_policy == XiPolicy::constant) return physics.xi;
  if (!(b_squared > 0.0)) return 0.0;       // beta = infinity
  const double beta = 2.0 * pressure / b_squared;
  if (beta < 2.0) return 1.0;
  if (beta < 10.0) return (10.0 - beta) / 8.0;
  return 0.0;
}

}  // namespace spmode
