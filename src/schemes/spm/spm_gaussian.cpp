// SPM instantiated for the gaussian kernel in 1, 2 and 3 dimensions (src/schemes/spm/spm_impl.hpp).
// One kernel per translation unit keeps each compile short and lets -j2 build them together.
#include "schemes/spm/spm_impl.hpp"

namespace spmode::spm_detail {
template std::unique_ptr<SpmRhs> make_spm_kernel<KernelKind::gaussian>(const SchemeSetup&,
                                                                const SpmOptions&);
}  // namespace spmode::spm_detail
