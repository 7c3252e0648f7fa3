// make_spm for library users: the SPM right-hand side with the default options.
#include "schemes/spm/spm_rhs.hpp"

namespace spmode {

std::unique_ptr<RightHandSide> make_spm(const SchemeSetup& setup) { return make_spm(setup, SpmOptions{}); }

}  // namespace spmode
