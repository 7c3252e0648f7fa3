// ic = "uniform": the background at rest on the lattice (initial_condition.hpp); no keys.
#include "setup/initial_condition.hpp"

namespace spmode {

const InitialConditionType& ic_uniform() {
  static const InitialConditionType type{.name = "uniform"};
  return type;
}

}  // namespace spmode
