// spmode dispersion: forwards to the linear-analysis command (dispersion.hpp).
#include "commands.hpp"
#include "spmode/dispersion.hpp"

namespace spmode::app {

int dispersion(int argc, char** argv) { return spmode::dispersion_command(argc, argv); }

}  // namespace spmode::app
