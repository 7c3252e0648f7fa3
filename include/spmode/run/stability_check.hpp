#pragma once
// A warning before a run that will go unstable: the lattice theory (★) of the scene's
// uniform background (docs/dispersion.md), evaluated for k along each lattice axis: along
// B0 lives the tensile instability of SPM (docs/method.md §4: at k dx = pi it needs
// xi >= (1 - beta)/2), and the 3D cubic lattice has transverse modes that grow too.
#include <optional>
#include <string>

#include "spmode/io/case.hpp"

namespace spmode {

struct StabilityForecast {
  double growth_rate = 0;  // max Im omega over k along the lattice axes, 1 / time
  double kdx = 0;          // where it is largest
  int k_axis = 0;          // along which axis k is there
  int field_axis = -1;     // the axis of B0, -1 without a field
  double e_folds = 0;      // growth_rate * t_end
  // The growing mode's displacement: along k (the tensile mode along B0, removed by
  // xi >= (1 - beta)/2) or across it (a transverse mode of the lattice, which xi does not
  // change: e.g. the 3D cubic lattice at kdx near pi, with or without B).
  bool transverse = false;
};

// For an SPM scene on a cubic lattice, without a field or with one along a lattice axis:
// the fastest growing mode of the uniform state over k along each lattice axis, or
// nullopt when every mode is stable or the theory does not apply (GSPM, close packing,
// oblique B0).
std::optional<StabilityForecast> forecast_instability(const CaseConfig& config);

// One line for stderr, or "" when there is nothing to say.
std::string stability_warning(const CaseConfig& config);

}  // namespace spmode
