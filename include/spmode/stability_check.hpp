#pragma once
// A warning before a run that will go unstable: the lattice theory (★) of the scene's
// uniform background (docs/dispersion.md), evaluated along B0 where the tensile
// instability of SPM lives (METHOD.md §4: at k dx = pi it needs xi >= (1 - beta)/2).
#include <optional>
#include <string>

#include "spmode/case.hpp"

namespace spmode {

struct StabilityForecast {
  double growth_rate = 0;  // max Im omega over k along B0, 1 / time
  double kdx = 0;          // where it is largest
  double e_folds = 0;      // growth_rate * t_end
  // The growing mode's displacement: along k (the tensile mode along B0, removed by
  // xi >= (1 - beta)/2) or across it (a transverse mode of the lattice, which xi does not
  // change: e.g. the 3D cubic lattice at kdx near pi, with or without B).
  bool transverse = false;
};

// For an SPM scene on a cubic lattice with a background field along a lattice axis:
// the fastest growing mode of the uniform state, or nullopt when every mode is stable
// or the theory does not apply (GSPM, close packing, oblique B0, no field).
std::optional<StabilityForecast> forecast_instability(const CaseConfig& config);

// One line for stderr, or "" when there is nothing to say.
std::string stability_warning(const CaseConfig& config);

}  // namespace spmode
