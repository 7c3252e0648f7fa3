// The keys of [parallel]: what a run on several MPI ranks does beyond one process's run
// (docs/parallel.md). A run on one process reads them and ignores them.
#include "io/case_schema.hpp"

namespace spmode::schema {

const Table& parallel_table() {
  static const Table table{
      "parallel",
      "",
      {boolean("rebalance", +[](CaseConfig& c) -> bool& { return c.parallel.rebalance; },
               {.meaning = "re-partition the particles among the MPI ranks mid-run, at a step boundary, when the "
                           "split has degraded (docs/parallel.md)",
                .used_by = "runs on several MPI ranks"}),
       number("rebalance_threshold", {0.0, 1.0, true, false},
              +[](CaseConfig& c) -> double& { return c.parallel.rebalance_threshold; },
              {.meaning = "re-partition when more than this share of the particles lies outside the Morton range "
                          "its rank held at the split (checked at each halo rebuild)",
               .used_by = "rebalance = true"}),
       boolean("overlap", +[](CaseConfig& c) -> bool& { return c.parallel.overlap; },
               {.meaning = "send the halo's second stage (the ghosts' h, rho and Omega) non-blocking and compute "
                           "the forces of the particles with no ghost neighbour meanwhile (docs/parallel.md)",
                .used_by = "SPM without the resistivity switch on several MPI ranks"})},
      nullptr};
  return table;
}

}  // namespace spmode::schema
