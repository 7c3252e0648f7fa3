#pragma once
// A restart's start from a snapshot (docs/case-files.md, restarts; docs/parallel.md,
// "Restart"): its state, time and next output index, checked against the case, and the
// integrator's cache to resume from. Private to src/run/.
#include <string>
#include <vector>

#include "spmode/core/scheme.hpp"
#include "spmode/core/state.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/io/case.hpp"
#include "spmode/run/distribution.hpp"

namespace spmode {

// The whole state of the snapshot at `path` into y (global layout L), checked against this
// case (the same scene and physics, the state's size, a time not past t_end, finite
// values); t and index become its time and the next output's index.
IntegratorRestart load_restart(const CaseConfig& config, const std::string& path, const StateLayout& L,
                               std::vector<double>& y, double& t, int& index);

// The same for one rank of a distributed run, which reads only what it needs: every rank
// reads the positions, the particles are split by them (dist.split), and each rank reads
// its share of the rows of the state and of the integrator's cache in index order, whose
// checksums are combined over the ranks, and the rows move to the ranks that own them
// (collective). y becomes a vector of the global layout L holding
// every position and this rank's particles' rows (NaN in the other rows: make_rhs reads
// only its own); the cache returned is in this rank's layout.
IntegratorRestart load_restart_part(const CaseConfig& config, const std::string& path, const StateLayout& L,
                                    const SchemeSetup& setup, RunDistribution& dist, std::vector<double>& y,
                                    double& t, int& index);

}  // namespace spmode
