#pragma once
// What reading a snapshot (snapshot_read.cpp) and reading an initial-condition file
// (particle_file.cpp) share: the checks on the file before HDF5 opens it, links, shapes
// and the stored size of a dataset, the CRC32 attributes (snapshot_read.cpp,
// snapshot_read_rows.cpp, hdf5_read.cpp). Private to src/io/.
#include <hdf5.h>

#include <cstddef>
#include <cstdint>
#include <new>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "io/snapshot_hdf5.hpp"

namespace spmode::snapshot_io {

// Refuses, with a Failure saying why, a path that is not a regular, non-empty HDF5 file:
// "no such file", "is a directory", "the file is empty (0 bytes)", "not an HDF5 file (no
// HDF5 signature)", truncated within the signature. Call it with HDF5 quiet (QuietHdf5).
void check_hdf5_file(const std::string& path);

// Marks a read under way (`reading`), so that HDF5's own descriptions of damage say so.
class ReadingScope {
 public:
  ReadingScope() { reading = true; }
  ~ReadingScope() { reading = false; }
  ReadingScope(const ReadingScope&) = delete;
  ReadingScope& operator=(const ReadingScope&) = delete;
};

// Whether `where`/`name` exists; a link into another file (external or user-defined) is
// refused, since following it would open a file the snapshot does not contain.
bool exists(hid_t loc, const std::string& where, const char* name);

// The extent of an open dataset (empty: a scalar), and as messages show it ("4x3", "scalar").
std::vector<hsize_t> dataset_dims(hid_t set, const std::string& full);
std::string shape_text(const std::vector<hsize_t>& dims);
// Refuses (Failure) an extent other than (rows) for columns <= 1, or (rows, columns);
// `note` follows the expected shape in the message.
void check_shape(const std::vector<hsize_t>& dims, std::size_t rows, std::size_t columns,
                 const std::string& full, const std::string& note = "");

// Refuses a dataset whose data cannot be what its shape says before anything is allocated
// for it: data in other files (external storage, virtual datasets), chunks larger than
// both the dataset and 64 MiB, or fewer stored bytes than the data needs (a damaged or
// hostile file could otherwise claim 2^31 rows in a few bytes). Compressed chunks may
// hold up to 1100 times their size (deflate's limit is about 1032).
void check_storage(hid_t set, const std::string& full, std::uint64_t bytes, std::size_t element);

// Whether attribute where/name exists; the number of values of an open attribute.
bool has_attribute(hid_t loc, const std::string& where, const char* name);
hssize_t attribute_points(hid_t attr, const std::string& name);

// A CRC32-style attribute: a scalar unsigned 32-bit integer, as write_snapshot writes it.
// Absent, or of another type (another code's attribute of the same name): nothing.
std::optional<std::uint32_t> read_crc(hid_t loc, const std::string& where, const char* name);

// Runs read() on the snapshot at path with HDF5 quiet, after check_hdf5_file: its errors
// and ours become one runtime_error naming the path.
template <class F>
auto read_guarded(const std::string& path, F&& read) {
  const auto error = [&](const std::string& why) {
    return std::runtime_error("snapshot " + path + ": " + why);
  };
  QuietHdf5 quiet;
  try {
    check_hdf5_file(path);
  } catch (const Failure& e) {
    throw error(e.what());
  }
  ReadingScope flag;
  try {
    return read();
  } catch (const Failure& e) {
    throw error(e.what());
  } catch (const std::bad_alloc&) {
    throw error("out of memory while reading");
  } catch (const std::length_error& e) {
    throw error(std::string("a size out of range: ") + e.what());
  }
}

}  // namespace spmode::snapshot_io
