// A restart's start from a snapshot (restart_load.hpp): the whole state on one process,
// or a rank's own rows in a distributed run (docs/parallel.md, "Restart").
#include "run/restart_load.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <sstream>
#include <stdexcept>
#include <utility>

#include "spmode/io/restart_rows.hpp"
#include "spmode/io/snapshot.hpp"
#include "spmode/run/run.hpp"

namespace spmode {

namespace {

// A restart must continue the same scene and physics (the integrator, t_end and outputs
// may change): the snapshot's resolved case and this one must agree line by line in
// [scene] (but t_end) and [physics] and their sub-tables.
void check_restart_case(const CaseConfig& config, const std::string& snapshot_case,
                        const std::string& path) {
  CaseConfig stored;
  try {
    stored = parse_case(snapshot_case, path + " (its Case attribute)");
  } catch (const CaseError& e) {
    throw std::runtime_error(path + ": its stored case does not parse: " + e.what());
  }
  auto physical_lines = [](const CaseConfig& c) {
    CaseConfig copy = c;
    copy.scene.t_end = 1.0;
    std::istringstream in(copy.resolved_toml());
    std::vector<std::string> lines;
    bool keep = false;
    for (std::string line; std::getline(in, line);) {
      if (!line.empty() && line[0] == '[')
        keep = line.rfind("[scene", 0) == 0 || line.rfind("[physics", 0) == 0;
      if (keep) lines.push_back(line);
    }
    return lines;
  };
  const auto mine = physical_lines(config), theirs = physical_lines(stored);
  for (std::size_t i = 0; i < std::max(mine.size(), theirs.size()); ++i) {
    const std::string a = i < mine.size() ? mine[i] : "(nothing)";
    const std::string b = i < theirs.size() ? theirs[i] : "(nothing)";
    if (a != b)
      throw std::runtime_error("cannot restart from " + path + ": its case has '" + b +
                               "' where this case has '" + a +
                               "' (a restart continues the same scene and physics)");
  }
}

// The checks of a snapshot's header against this case (restart data of the right size for
// the global layout L, the same scene and physics, an output index, a time not past
// t_end); sets t and the next output's index.
void check_restart_header(const CaseConfig& config, const Snapshot& snap, const std::string& path,
                          std::size_t state_values, const StateLayout& L, double& t, int& index) {
  if (!snap.stats.count("output_index") || state_values == 0)
    throw std::runtime_error(path + ": not a spmode snapshot with restart data");
  check_restart_case(config, snap.case_toml, path);
  if (state_values != L.size())
    throw std::runtime_error(path + ": its state has " + std::to_string(state_values) + " values, this case needs " +
                             std::to_string(L.size()));
  t = snap.time;
  const double index_value = snap.stats.at("output_index");
  if (!(index_value >= 0 && index_value < 9999) || index_value != std::floor(index_value))
    throw std::runtime_error(path + ": its output index " + std::to_string(index_value) +
                             " is not a snapshot number");
  index = static_cast<int>(index_value) + 1;
  if (!std::isfinite(t) || t > config.scene.t_end * (1 + 1e-12))
    throw std::runtime_error(path + ": its time t = " + std::to_string(t) + " is past scene.t_end = " +
                             std::to_string(config.scene.t_end) +
                             ": nothing to continue (raise it, e.g. --set scene.t_end=" +
                             std::to_string(2 * config.scene.t_end) + ")");
}

// The first non-finite position, by global particle index (every rank reads them all).
void check_positions(const std::vector<double>& x, int dim, const std::string& path) {
  for (std::size_t i = 0; i < x.size(); ++i)
    if (!std::isfinite(x[i])) {
      std::ostringstream s;
      s << path << ": its state is damaged: non-finite position component " << i % dim << " = " << x[i]
        << " at particle " << i / dim;
      throw std::runtime_error(s.str());
    }
}

}  // namespace

IntegratorRestart load_restart(const CaseConfig& config, const std::string& path, const StateLayout& L,
                               std::vector<double>& y, double& t, int& index) {
  Snapshot snap = read_snapshot(path);
  check_restart_header(config, snap, path, snap.solver_state.size(), L, t, index);
  IntegratorRestart resume = {std::move(snap.restart_derivative), snap.restart_courant_dt,
                              std::move(snap.restart_previous_derivative), snap.restart_previous_dt};
  y = std::move(snap.solver_state);
  if (auto bad = find_non_finite(L, y)) throw std::runtime_error(path + ": its state is damaged: " + *bad);
  return resume;
}

IntegratorRestart load_restart_part(const CaseConfig& config, const std::string& path, const StateLayout& L,
                                    const SchemeSetup& setup, RunDistribution& dist, std::vector<double>& y,
                                    double& t, int& index) {
  const Snapshot head = read_snapshot_header(path);
  check_restart_header(config, head, path, head.state_layout.size(), L, t, index);
  const std::vector<double> x = read_restart_positions(path, L);
  check_positions(x, L.dim, path);
  dist.split(setup, x);
  // Each rank reads one run of rows of every block, its share in index order (few chunks
  // of the file each), and the rows then move to the ranks that own them.
  const auto [first, end] = dist.index_order_rows();
  std::vector<std::size_t> share(end - first);
  std::iota(share.begin(), share.end(), first);
  RestartRows part = read_restart_rows(path, L, share);
  // Every rank holds the same file, so the same datasets; the checksums need all ranks' shares.
  std::array<std::uint32_t, 3> crc = part.crc_share;
  dist.xor_over_ranks(crc);
  for (std::size_t i = 0; i < crc.size(); ++i)
    if (part.crc[i] && !restart_crc_matches(crc[i], L.size(), *part.crc[i]))
      throw std::runtime_error("snapshot " + path + ": dataset " + kRestartDatasets[i] +
                               ": checksum mismatch: the file is damaged (CRC-32)");
  const std::span<const std::size_t> rows = dist.own_particles();
  StateLayout read = L, mine = L;
  read.n = share.size();
  mine.n = rows.size();
  for (std::size_t i = 0; i < part.values.size(); ++i) {
    if (!part.present[i]) continue;  // the same on every rank (the same file)
    std::vector<double>& v = part.values[i];
    std::vector<double> own(mine.size());
    for (int bi = 0; bi < kNumBlocks; ++bi) {
      const auto b = static_cast<Block>(bi);
      if (L.width(b) == 0) continue;
      const std::vector<double> block =
          dist.from_index_order(std::span<const double>(v).subspan(read.offset(b), read.block_size(b)), L.width(b));
      std::copy(block.begin(), block.end(), own.begin() + static_cast<std::ptrdiff_t>(mine.offset(b)));
    }
    v = std::move(own);
  }
  if (auto bad = find_non_finite(mine, part.values[0]))
    throw std::runtime_error(path + ": its state is damaged: " + *bad + " (of this rank's particles)");
  // The global vector make_rhs takes: every position, this rank's rows, NaN elsewhere.
  y.assign(L.size(), std::numeric_limits<double>::quiet_NaN());
  std::copy(x.begin(), x.end(), y.begin());
  for (int bi = 1; bi < kNumBlocks; ++bi) {
    const auto b = static_cast<Block>(bi);
    const std::size_t w = L.width(b);
    for (std::size_t k = 0; k < rows.size(); ++k)
      for (std::size_t c = 0; c < w; ++c) y[L.offset(b) + rows[k] * w + c] = part.values[0][mine.offset(b) + k * w + c];
  }
  return {std::move(part.values[1]), head.restart_courant_dt, std::move(part.values[2]), head.restart_previous_dt};
}

}  // namespace spmode
