// Reading HDF5 files safely (hdf5_read.hpp): the checks before HDF5 opens a file, and
// those on a dataset's links, shape and storage before anything is allocated for it.
#include "io/hdf5_read.hpp"

#include <sys/stat.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstdio>
#include <cstring>

namespace spmode::snapshot_io {

namespace {

// Why a file that is not HDF5 is not: a few bytes of the signature only (cut short while
// being written or copied), or something else.
std::string not_hdf5_reason(const std::string& path, std::uintmax_t size) {
  static const unsigned char signature[8] = {0x89, 'H', 'D', 'F', '\r', '\n', 0x1a, '\n'};
  unsigned char head[8] = {};
  std::size_t got = 0;
  if (std::FILE* f = std::fopen(path.c_str(), "rb")) {
    got = std::fread(head, 1, sizeof head, f);
    std::fclose(f);
  }
  if (size < sizeof signature && got == size && std::memcmp(head, signature, got) == 0)
    return "the file is truncated (" + std::to_string(size) +
           " bytes, not even the 8-byte HDF5 signature)";
  return "not an HDF5 file (no HDF5 signature)";
}

}  // namespace

void check_hdf5_file(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw Failure(errno == ENOENT ? "no such file" : "cannot inspect the file: " + system_error_text(errno));
  if (S_ISDIR(st.st_mode)) throw Failure("is a directory, not a file");
  if (!S_ISREG(st.st_mode)) throw Failure("is not a regular file");
  if (st.st_size == 0) throw Failure("the file is empty (0 bytes)");
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 < 0) {
    const std::string reason = describe(current_error());
    throw Failure("cannot open the file" + (reason.empty() ? "" : ": " + reason));
  }
  if (is_hdf5 == 0) throw Failure(not_hdf5_reason(path, static_cast<std::uintmax_t>(st.st_size)));
}

bool has_attribute(hid_t loc, const std::string& where, const char* name) {
  const htri_t e = H5Aexists(loc, name);
  if (e < 0) raise("cannot look up attribute " + where + "/" + name);
  return e > 0;
}

hssize_t attribute_points(hid_t attr, const std::string& name) {
  Handle sp(H5Aget_space(attr), H5Sclose, "cannot get the space of attribute " + name);
  const hssize_t points = H5Sget_simple_extent_npoints(sp.get());
  if (points < 0) raise("cannot count the values of attribute " + name);
  return points;
}


std::optional<std::uint32_t> read_crc(hid_t loc, const std::string& where, const char* name) {
  if (!has_attribute(loc, where, name)) return std::nullopt;
  const std::string full = where + "/" + name;
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, "cannot open attribute " + full);
  Handle type(H5Aget_type(attr.get()), H5Tclose, "cannot get the type of attribute " + full);
  if (H5Tget_class(type.get()) != H5T_INTEGER || H5Tget_size(type.get()) != 4 ||
      H5Tget_sign(type.get()) != H5T_SGN_NONE || attribute_points(attr.get(), full) != 1)
    return std::nullopt;
  std::uint32_t crc = 0;
  check(H5Aread(attr.get(), H5T_NATIVE_UINT32, &crc), "cannot read attribute " + full);
  return crc;
}

bool exists(hid_t loc, const std::string& where, const char* name) {
  const std::string full = where + "/" + name;
  const htri_t e = H5Lexists(loc, name, H5P_DEFAULT);
  if (e < 0) raise("cannot look up " + full);
  if (e == 0) return false;
  H5L_info_t info;
  check(H5Lget_info(loc, name, &info, H5P_DEFAULT), "cannot look up " + full);
  if (info.type != H5L_TYPE_HARD && info.type != H5L_TYPE_SOFT)
    throw Failure(full + " is a link to another file, which is not followed");
  return true;
}

std::vector<hsize_t> dataset_dims(hid_t set, const std::string& full) {
  Handle sp(H5Dget_space(set), H5Sclose, "cannot get the space of dataset " + full);
  const int rank = H5Sget_simple_extent_ndims(sp.get());
  if (rank < 0) raise("cannot get the rank of dataset " + full);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (H5Sget_simple_extent_dims(sp.get(), dims.data(), nullptr) < 0)
    raise("cannot get the shape of dataset " + full);
  return dims;
}

std::string shape_text(const std::vector<hsize_t>& dims) {
  std::string shape;
  for (auto d : dims) {
    if (!shape.empty()) shape += 'x';
    shape += std::to_string(d);
  }
  return shape.empty() ? "scalar" : shape;
}

void check_shape(const std::vector<hsize_t>& dims, std::size_t rows, std::size_t columns,
                 const std::string& full, const std::string& note) {
  const bool ok = columns > 1 ? (dims.size() == 2 && dims[0] == rows && dims[1] == columns)
                              : (dims.size() == 1 && dims[0] == rows);
  if (!ok)
    throw Failure("dataset " + full + " has shape " + shape_text(dims) + ", expected " +
                  std::to_string(rows) + (columns > 1 ? "x" + std::to_string(columns) : "") + note);
}

void check_storage(hid_t set, const std::string& full, std::uint64_t bytes, std::size_t element) {
  Handle dcpl(H5Dget_create_plist(set), H5Pclose, "cannot get the properties of dataset " + full);
  const H5D_layout_t layout = H5Pget_layout(dcpl.get());
  if (layout < 0) raise("cannot get the layout of dataset " + full);
  if (layout == H5D_VIRTUAL) throw Failure("dataset " + full + " is virtual (data in other files)");
  const int external = H5Pget_external_count(dcpl.get());
  if (external < 0) raise("cannot inspect the storage of dataset " + full);
  if (external > 0) throw Failure("dataset " + full + " keeps its data in external files");
  bool compressed = false;
  if (layout == H5D_CHUNKED) {
    std::array<hsize_t, H5S_MAX_RANK> chunk{};
    const int rank = H5Pget_chunk(dcpl.get(), H5S_MAX_RANK, chunk.data());
    if (rank < 0) raise("cannot get the chunks of dataset " + full);
    long double chunk_bytes = static_cast<long double>(element);
    for (int i = 0; i < rank; ++i) chunk_bytes *= static_cast<long double>(chunk[i]);
    if (chunk_bytes > std::max<long double>(bytes, 64.0L * 1024 * 1024))
      throw Failure("dataset " + full + " has chunks of " + std::to_string(static_cast<unsigned long long>(chunk_bytes)) +
                    " bytes, more than its data");
    const int filters = H5Pget_nfilters(dcpl.get());
    if (filters < 0) raise("cannot inspect the filters of dataset " + full);
    for (int i = 0; i < filters; ++i) {
      unsigned flags = 0, config = 0;
      std::size_t values = 0;
      const H5Z_filter_t id = H5Pget_filter2(dcpl.get(), static_cast<unsigned>(i), &flags,
                                             &values, nullptr, 0, nullptr, &config);
      if (id < 0) raise("cannot inspect the filters of dataset " + full);
      if (id != H5Z_FILTER_FLETCHER32 && id != H5Z_FILTER_SHUFFLE) compressed = true;
    }
  }
  if (bytes == 0) return;
  const hsize_t stored = H5Dget_storage_size(set);
  const long double limit = static_cast<long double>(stored) * (compressed ? 1100.0L : 1.0L);
  if (static_cast<long double>(bytes) > limit)
    throw Failure("dataset " + full + " stores " + std::to_string(stored) + " bytes for " +
                  std::to_string(bytes) + " bytes of data: the file is damaged or incomplete");
}

}  // namespace spmode::snapshot_io
