#pragma once
// One process's part of a snapshot's restart data in a distributed restart
// (docs/parallel.md, "Restart"): the position block of /Restart/State, which every process
// needs for the split, then only a given set of rows of every block of /Restart/State,
// /Restart/Derivative and /Restart/PreviousDerivative (hyperslab reads, the serial HDF5
// reader on each process; src/run/restart_load.cpp reads each rank's share of the rows in
// index order, then moves them to their owners). A dataset's CRC32 attribute covers all its rows: each process
// returns its rows' share (the raw CRC-32 of each run of its rows, shifted by the bytes
// that follow the run: src/io/crc32.hpp), and the shares XORed over the processes, whose
// rows cover the dataset once, give its CRC-32 (restart_crc_matches).
#include <array>
#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "spmode/core/state.hpp"

namespace spmode {

// The position block (layout.n x layout.dim values) of /Restart/State, whose state has the
// global `layout`. Errors as read_snapshot's ("snapshot PATH: ...").
std::vector<double> read_restart_positions(const std::string& path, const StateLayout& layout);

struct RestartRows {
  // In the layout of the rows (`layout` with n = rows.size()): state, derivative, previous
  // derivative; a derivative the file does not hold stays empty (present: false).
  std::array<std::vector<double>, 3> values;
  std::array<bool, 3> present{};
  // Per dataset: this process's share of its CRC-32, and its CRC32 attribute where the
  // file has one over the values as written (little-endian doubles).
  std::array<std::uint32_t, 3> crc_share{};
  std::array<std::optional<std::uint32_t>, 3> crc{};
};
inline constexpr std::array<const char*, 3> kRestartDatasets = {"/Restart/State", "/Restart/Derivative",
                                                                "/Restart/PreviousDerivative"};

// The rows `rows` (global particle indices, ascending) of every block of the restart
// datasets of the snapshot at path, whose state has the global `layout`.
RestartRows read_restart_rows(const std::string& path, const StateLayout& layout, std::span<const std::size_t> rows);

// Whether the XOR of every process's crc_share of a dataset of `values` doubles is `crc`.
bool restart_crc_matches(std::uint32_t shares, std::size_t values, std::uint32_t crc);

}  // namespace spmode
