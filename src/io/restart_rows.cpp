// One process's rows of a snapshot's restart data (restart_rows.hpp): hyperslab reads of
// /Restart/State and the derivatives with the same checks as read_snapshot (shape, type,
// stored size before anything is allocated) and each dataset's CRC-32 share.
#include "spmode/io/restart_rows.hpp"

#include <hdf5.h>

#include <utility>

#include "io/crc32.hpp"
#include "io/hdf5_read.hpp"
#include "io/snapshot_hdf5.hpp"

namespace spmode {

namespace {

using namespace snapshot_io;

// Ranges of values (first, count) of a 1-D dataset, ascending and disjoint.
using Ranges = std::vector<std::pair<std::size_t, std::size_t>>;

// The values of every block of a state-layout vector at the rows `rows` (ascending): per
// block, one range per run of consecutive rows, in the order of the rows' own layout.
Ranges row_ranges(const StateLayout& layout, std::span<const std::size_t> rows) {
  Ranges out;
  for (int bi = 0; bi < kNumBlocks; ++bi) {
    const auto b = static_cast<Block>(bi);
    const std::size_t w = layout.width(b);
    for (std::size_t k = 0; k < rows.size() && w > 0;) {
      std::size_t end = k + 1;
      while (end < rows.size() && rows[end] == rows[end - 1] + 1) ++end;
      out.emplace_back(layout.offset(b) + rows[k] * w, (end - k) * w);
      k = end;
    }
  }
  return out;
}

struct RangesRead {
  std::vector<double> values;
  std::uint32_t crc_share = 0;
  std::optional<std::uint32_t> crc;
};

// Reads the ranges of the 1-D dataset where/name of `size` numbers into consecutive
// values, with their share of its CRC-32.
RangesRead read_ranges(hid_t loc, const std::string& where, const char* name, std::size_t size,
                       const Ranges& ranges) {
  const std::string full = where + "/" + name;
  Handle set(H5Dopen2(loc, name, H5P_DEFAULT), H5Dclose, "cannot open dataset " + full);
  check_shape(dataset_dims(set.get(), full), size, 1, full);
  Handle type(H5Dget_type(set.get()), H5Tclose, "cannot get the type of dataset " + full);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_INTEGER && cls != H5T_FLOAT) throw Failure("dataset " + full + " does not hold numbers");
  const std::size_t element = H5Tget_size(type.get());
  if (element == 0 || element > 16)
    throw Failure("dataset " + full + " has " + std::to_string(element) + "-byte numbers");
  check_storage(set.get(), full, std::uint64_t{size} * element, element);
  RangesRead out;
  std::size_t count = 0;
  for (const auto& r : ranges) count += r.second;
  out.values.resize(count);
  if (count > 0) {
    Handle file_space(H5Dget_space(set.get()), H5Sclose, "cannot get the space of dataset " + full);
    for (std::size_t i = 0; i < ranges.size(); ++i) {
      const hsize_t start = ranges[i].first, n = ranges[i].second;
      check(H5Sselect_hyperslab(file_space.get(), i == 0 ? H5S_SELECT_SET : H5S_SELECT_OR, &start, nullptr, &n,
                                nullptr),
            "cannot select rows of dataset " + full);
    }
    const hsize_t mem_count = count;
    Handle mem_space(H5Screate_simple(1, &mem_count, nullptr), H5Sclose, "cannot create a memory space");
    check(H5Dread(set.get(), H5T_NATIVE_DOUBLE, mem_space.get(), file_space.get(), H5P_DEFAULT, out.values.data()),
          "cannot read dataset " + full);
  }
  const htri_t as_written = H5Tequal(type.get(), H5T_IEEE_F64LE);
  if (as_written < 0) raise("cannot compare the type of dataset " + full);
  if (as_written > 0) out.crc = read_crc(set.get(), full, "CRC32");
  std::size_t at = 0;
  for (const auto& [first, n] : ranges) {
    const std::uint32_t raw = raw_crc_of(std::span<const double>(out.values.data() + at, n));
    out.crc_share ^= crc_shift(raw, (size - first - n) * sizeof(double));
    at += n;
  }
  return out;
}

// Runs read(group /Restart) on the file at path (the POSIX driver, as read_snapshot).
template <class F>
auto with_restart_group(const std::string& path, F&& read) {
  return read_guarded(path, [&] {
    Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file access properties");
    check(H5Pset_fapl_sec2(fapl.get()), "cannot select the POSIX file driver");
    Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose, "cannot open the file");
    if (!exists(file.get(), "", "Restart")) throw Failure("group /Restart is missing: no restart data");
    Handle restart(H5Gopen2(file.get(), "Restart", H5P_DEFAULT), H5Gclose, "cannot open group /Restart");
    if (!exists(restart.get(), "/Restart", "State")) throw Failure("dataset /Restart/State is missing");
    auto out = read(restart.get());
    restart.close("cannot close group /Restart");
    file.close("cannot close the file");
    return out;
  });
}

}  // namespace

std::vector<double> read_restart_positions(const std::string& path, const StateLayout& layout) {
  return with_restart_group(path, [&](hid_t g) {
    const std::size_t n = layout.n * static_cast<std::size_t>(layout.dim);
    return read_ranges(g, "/Restart", "State", layout.size(), {{0, n}}).values;
  });
}

RestartRows read_restart_rows(const std::string& path, const StateLayout& layout, std::span<const std::size_t> rows) {
  const Ranges ranges = row_ranges(layout, rows);
  return with_restart_group(path, [&](hid_t g) {
    RestartRows out;
    constexpr const char* kNames[] = {"State", "Derivative", "PreviousDerivative"};  // kRestartDatasets'
    for (std::size_t i = 0; i < kRestartDatasets.size(); ++i) {
      const char* name = kNames[i];
      if (i > 0 && !exists(g, "/Restart", name)) continue;
      RangesRead part = read_ranges(g, "/Restart", name, layout.size(), ranges);
      out.values[i] = std::move(part.values);
      out.present[i] = true;
      out.crc_share[i] = part.crc_share;
      out.crc[i] = part.crc;
    }
    return out;
  });
}

bool restart_crc_matches(std::uint32_t shares, std::size_t values, std::uint32_t crc) {
  return crc_from_pieces(shares, std::uint64_t{values} * sizeof(double)) == crc;
}

}  // namespace spmode
