// Reading a snapshot (snapshot.hpp): shapes, types and stored sizes checked before
// anything is allocated, the CRC-32 attributes against the bytes read, and HDF5's error
// stack turned into one line: truncated, damaged (which dataset, or metadata), or what
// is missing (snapshot.cpp: the integrity scheme and HDF5's errors).
#include "spmode/io/snapshot.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cerrno>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <new>
#include <optional>
#include <span>
#include <utility>
#include <stdexcept>
#include <string>
#include <type_traits>
#include <vector>

#include "io/crc32.hpp"
#include "io/hdf5_read.hpp"
#include "io/snapshot_hdf5.hpp"

namespace spmode {

namespace {

using namespace snapshot_io;

// The number of values of attribute where/name (which exists).
hssize_t attribute_count(hid_t loc, const std::string& where, const char* name) {
  const std::string full = where + "/" + name;
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, "cannot open attribute " + full);
  return attribute_points(attr.get(), full);
}

// Refuses anything but `count` numbers, before HDF5 converts them into `count` slots.
void check_numbers(hid_t attr, const std::string& name, hssize_t count) {
  const hssize_t points = attribute_points(attr, name);
  if (points != count)
    throw Failure("attribute " + name + " has " + std::to_string(points) + " values, expected " +
                  std::to_string(count));
  Handle type(H5Aget_type(attr), H5Tclose, "cannot get the type of attribute " + name);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_INTEGER && cls != H5T_FLOAT)
    throw Failure("attribute " + name + " does not hold numbers");
}

// Reads an attribute of `count` elements (1 for a scalar) as mem_type.
void read_attribute(hid_t loc, const std::string& where, const char* name, hid_t mem_type,
                    void* out, hssize_t count) {
  const std::string full = where + "/" + name;
  if (!has_attribute(loc, where, name)) throw Failure("attribute " + full + " is missing");
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, "cannot open attribute " + full);
  check_numbers(attr.get(), full, count);
  check(H5Aread(attr.get(), mem_type, out), "cannot read attribute " + full);
}

double read_double(hid_t loc, const std::string& where, const char* name) {
  double x = 0.0;
  read_attribute(loc, where, name, H5T_NATIVE_DOUBLE, &x, 1);
  return x;
}
long long read_integer(hid_t loc, const std::string& where, const char* name) {
  long long x = 0;
  read_attribute(loc, where, name, H5T_NATIVE_LLONG, &x, 1);
  return x;
}

std::string read_string(hid_t attr_id, const std::string& name) {
  Handle type(H5Aget_type(attr_id), H5Tclose, "cannot get the type of attribute " + name);
  if (H5Tget_class(type.get()) != H5T_STRING)
    throw Failure("attribute " + name + " is not a string");
  if (const hssize_t points = attribute_points(attr_id, name); points != 1)
    throw Failure("attribute " + name + " has " + std::to_string(points) +
                  " strings, expected 1");
  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) raise("cannot inspect the string type of attribute " + name);
  if (variable > 0) {
    Handle mem(H5Tcopy(H5T_C_S1), H5Tclose, "cannot copy the string type");
    check(H5Tset_size(mem.get(), H5T_VARIABLE), "cannot size a variable string");
    char* text = nullptr;
    check(H5Aread(attr_id, mem.get(), &text), "cannot read attribute " + name);
    std::string out = text ? text : "";
    H5free_memory(text);
    return out;
  }
  const std::size_t size = H5Tget_size(type.get());
  if (size == 0) raise("cannot get the size of attribute " + name);
  std::string buffer(size, '\0');
  check(H5Aread(attr_id, type.get(), buffer.data()), "cannot read attribute " + name);
  return without_padding(std::move(buffer));
}

std::string read_named_string(hid_t loc, const std::string& where, const char* name) {
  const std::string full = where + "/" + name;
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, "cannot open attribute " + full);
  return read_string(attr.get(), full);
}

// Calls f(attribute id, name) for every attribute of loc.
template <class F>
void for_each_attribute(hid_t loc, const std::string& where, F&& f) {
  H5O_info_t info;
  check(H5Oget_info2(loc, &info, H5O_INFO_NUM_ATTRS), "cannot inspect " + where);
  for (hsize_t i = 0; i < info.num_attrs; ++i) {
    Handle attr(H5Aopen_by_idx(loc, ".", H5_INDEX_NAME, H5_ITER_INC, i, H5P_DEFAULT, H5P_DEFAULT),
                H5Aclose, "cannot open an attribute of " + where);
    const ssize_t len = H5Aget_name(attr.get(), 0, nullptr);
    if (len < 0) raise("cannot get an attribute name in " + where);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    if (H5Aget_name(attr.get(), name.size(), name.data()) < 0)
      raise("cannot get an attribute name in " + where);
    name.resize(static_cast<std::size_t>(len));
    f(attr.get(), name);
  }
}

// Reads dataset `name` of shape (rows) or (rows, columns) into out (cleared if absent and
// optional), and checks its CRC32 attribute where it has one and is stored as
// write_snapshot stores it (`file_type`).
template <class T>
void read_dataset(hid_t loc, const std::string& where, const char* name, hid_t mem_type,
                  hid_t file_type, std::size_t rows, std::size_t columns, bool optional,
                  std::vector<T>& out) {
  out.clear();
  const std::string full = where + "/" + name;
  if (!exists(loc, where, name)) {
    if (optional) return;
    throw Failure("dataset " + full + " is missing");
  }
  Handle set(H5Dopen2(loc, name, H5P_DEFAULT), H5Dclose, "cannot open dataset " + full);
  check_shape(dataset_dims(set.get(), full), rows, columns, full);
  Handle type(H5Dget_type(set.get()), H5Tclose, "cannot get the type of dataset " + full);
  const H5T_class_t cls = H5Tget_class(type.get());
  if (cls != H5T_INTEGER && (cls != H5T_FLOAT || std::is_integral_v<T>))
    throw Failure("dataset " + full + " does not hold " +
                  (std::is_integral_v<T> ? "integers" : "numbers"));
  const std::size_t element = H5Tget_size(type.get());
  if (element == 0 || element > 16)
    throw Failure("dataset " + full + " has " + std::to_string(element) + "-byte numbers");
  const std::size_t values = rows * std::max<std::size_t>(columns, 1);
  check_storage(set.get(), full, std::uint64_t{values} * element, element);
  out.resize(values);
  if (!out.empty())
    check(H5Dread(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()),
          "cannot read dataset " + full);
  const htri_t as_written = H5Tequal(type.get(), file_type);
  if (as_written < 0) raise("cannot compare the type of dataset " + full);
  if (as_written > 0)
    if (const auto crc = read_crc(set.get(), full, "CRC32");
        crc && *crc != crc_of(std::span<const T>(out)))
      throw Failure("dataset " + full + ": checksum mismatch: the file is damaged (CRC-32)");
}

// The particle count a restart state may claim: far more than any file holds, small
// enough that its size in doubles cannot overflow.
constexpr long long kMaxRestartParticles = 1LL << 40;

void read_restart(hid_t file, Snapshot& s, bool with_data) {
  Handle restart(H5Gopen2(file, "Restart", H5P_DEFAULT), H5Gclose, "cannot open group /Restart");
  const hid_t g = restart.get();
  const std::string w = "/Restart", ws = "/Restart/State";
  if (!exists(g, w, "State")) throw Failure("dataset /Restart/State is missing");
  RestartScalars scalars;
  {
    Handle set(H5Dopen2(g, "State", H5P_DEFAULT), H5Dclose, "cannot open dataset " + ws);
    const hid_t d = set.get();
    scalars.time = read_double(d, ws, "Time");
    scalars.dimension = read_integer(d, ws, "Dimension");
    scalars.num_particles = read_integer(d, ws, "NumParticles");
    scalars.has_energy = read_integer(d, ws, "HasEnergy");
    scalars.step_size = read_double(d, ws, "StepSize");
    scalars.step_count = read_integer(d, ws, "StepCount");
    for (auto [name, flag] : {std::pair{"HasCleaning", &scalars.has_cleaning},
                              std::pair{"HasAlphaVisc", &scalars.has_alpha_visc}}) {
      if (H5Aexists(d, name) > 0) *flag = read_integer(d, ws, name);
      if (*flag != 0 && *flag != 1)
        throw Failure(ws + " " + name + " = " + std::to_string(*flag) + " is not 0 or 1");
    }
    if (scalars.dimension < 1 || scalars.dimension > 3)
      throw Failure(ws + " Dimension = " + std::to_string(scalars.dimension) +
                    " is not 1, 2 or 3");
    if (scalars.num_particles < 0 || scalars.num_particles > kMaxRestartParticles)
      throw Failure(ws + " NumParticles = " + std::to_string(scalars.num_particles) +
                    " is out of range");
    if (exists(g, w, "Derivative")) {
      Handle dset(H5Dopen2(g, "Derivative", H5P_DEFAULT), H5Dclose,
                  "cannot open dataset /Restart/Derivative");
      scalars.courant_dt = read_double(dset.get(), "/Restart/Derivative", "CourantDt");
    }
    if (exists(g, w, "PreviousDerivative")) {
      Handle dset(H5Dopen2(g, "PreviousDerivative", H5P_DEFAULT), H5Dclose,
                  "cannot open dataset /Restart/PreviousDerivative");
      scalars.previous_dt = read_double(dset.get(), "/Restart/PreviousDerivative", "PreviousDt");
    }
    if (const auto crc = read_crc(d, ws, "RestartCRC32"); crc && *crc != scalars.crc())
      throw Failure(ws + ": the restart attributes' checksum does not match: the file is damaged");
  }
  s.restart_time = scalars.time;
  s.state_layout.dim = static_cast<int>(scalars.dimension);
  s.state_layout.n = static_cast<std::size_t>(scalars.num_particles);
  s.state_layout.has_energy = scalars.has_energy != 0;
  s.state_layout.has_cleaning = scalars.has_cleaning != 0;
  s.state_layout.has_alpha_visc = scalars.has_alpha_visc != 0;
  s.restart_dt = scalars.step_size;
  s.restart_step = static_cast<long>(scalars.step_count);
  s.restart_courant_dt = scalars.courant_dt.value_or(0.0);
  s.restart_previous_dt = scalars.previous_dt.value_or(0.0);
  if (!with_data) return;
  const std::size_t size = s.state_layout.size();
  const hid_t dbl = H5T_NATIVE_DOUBLE, f64 = H5T_IEEE_F64LE;
  read_dataset(g, w, "State", dbl, f64, size, 1, false, s.solver_state);
  read_dataset(g, w, "Derivative", dbl, f64, size, 1, true, s.restart_derivative);
  read_dataset(g, w, "PreviousDerivative", dbl, f64, size, 1, true, s.restart_previous_derivative);
}

// The whole snapshot, or with_data = false its header and restart scalars only.
Snapshot read_file(const std::string& path, bool with_data) {
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file access properties");
  check(H5Pset_fapl_sec2(fapl.get()), "cannot select the POSIX file driver");
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, fapl.get()), H5Fclose, "cannot open the file");
  Snapshot s;
  std::size_t n = 0;
  {
    if (!exists(file.get(), "", "Header"))
      throw Failure("group /Header is missing: not a GADGET-style snapshot");
    Handle header(H5Gopen2(file.get(), "Header", H5P_DEFAULT), H5Gclose,
                  "cannot open group /Header");
    const hid_t h = header.get();
    const std::string w = "/Header";
    std::array<int, 6> counts{};
    read_attribute(h, w, "NumPart_ThisFile", H5T_NATIVE_INT, counts.data(), 6);
    if (counts[0] < 0) throw Failure("/Header/NumPart_ThisFile[0] is negative");
    n = static_cast<std::size_t>(counts[0]);
    s.time = read_double(h, w, "Time");
    const long long dim = has_attribute(h, w, "Dimension") ? read_integer(h, w, "Dimension") : 3;
    if (dim < 1 || dim > 3)
      throw Failure("/Header/Dimension = " + std::to_string(dim) + " is not 1, 2 or 3");
    s.dim = static_cast<int>(dim);
    if (has_attribute(h, w, "BoxSizeVector")) {
      read_attribute(h, w, "BoxSizeVector", H5T_NATIVE_DOUBLE, s.box_size.data(), 3);
    } else if (has_attribute(h, w, "BoxSize") && attribute_count(h, w, "BoxSize") == 3) {
      read_attribute(h, w, "BoxSize", H5T_NATIVE_DOUBLE, s.box_size.data(), 3);  // SWIFT's
    } else {
      const double box = read_double(h, w, "BoxSize");  // GADGET's cube
      s.box_size = {box, box, box};
    }
    if (has_attribute(h, w, "BoxMin"))
      read_attribute(h, w, "BoxMin", H5T_NATIVE_DOUBLE, s.box_min.data(), 3);
    s.periodic = {true, true, true};
    if (has_attribute(h, w, "Periodic")) {
      std::array<int, 3> periodic{};
      read_attribute(h, w, "Periodic", H5T_NATIVE_INT, periodic.data(), 3);
      for (int d = 0; d < 3; ++d) s.periodic[d] = periodic[d] != 0;
    }
    if (has_attribute(h, w, "Case")) s.case_toml = read_named_string(h, w, "Case");
    if (const auto crc = read_crc(h, w, "CaseCRC32"); crc && *crc != crc_of_text(s.case_toml))
      throw Failure("/Header/Case: checksum mismatch: the file is damaged (CRC-32)");
    if (exists(h, w, "SolverStats")) {
      Handle stats(H5Gopen2(h, "SolverStats", H5P_DEFAULT), H5Gclose,
                   "cannot open group /Header/SolverStats");
      for_each_attribute(stats.get(), "/Header/SolverStats", [&](hid_t attr, const std::string& name) {
        const std::string full = "/Header/SolverStats/" + name;
        check_numbers(attr, full, 1);
        double x = 0.0;
        check(H5Aread(attr, H5T_NATIVE_DOUBLE, &x), "cannot read attribute " + full);
        s.stats[name] = x;
      });
    }
    if (exists(h, w, "RunInfo")) {
      Handle info(H5Gopen2(h, "RunInfo", H5P_DEFAULT), H5Gclose,
                  "cannot open group /Header/RunInfo");
      for_each_attribute(info.get(), "/Header/RunInfo", [&](hid_t attr, const std::string& name) {
        s.string_attrs[name] = read_string(attr, "/Header/RunInfo/" + name);
      });
    }
  }
  if (with_data) {
    if (!exists(file.get(), "", "PartType0"))
      throw Failure("group /PartType0 is missing: the file has no gas particles");
    Handle gas(H5Gopen2(file.get(), "PartType0", H5P_DEFAULT), H5Gclose,
               "cannot open group /PartType0");
    const hid_t g = gas.get();
    const std::string w = "/PartType0";
    const hid_t dbl = H5T_NATIVE_DOUBLE, f64 = H5T_IEEE_F64LE;
    read_dataset(g, w, "Coordinates", dbl, f64, n, 3, false, s.coordinates);
    read_dataset(g, w, "Velocities", dbl, f64, n, 3, false, s.velocities);
    read_dataset(g, w, "Masses", dbl, f64, n, 1, false, s.masses);
    read_dataset(g, w, "ParticleIDs", H5T_NATIVE_UINT64, H5T_STD_U64LE, n, 1, false, s.ids);
    read_dataset(g, w, "SmoothingLength", dbl, f64, n, 1, true, s.smoothing_length);
    read_dataset(g, w, "Density", dbl, f64, n, 1, true, s.density);
    read_dataset(g, w, "MagneticField", dbl, f64, n, 3, true, s.magnetic_field);
    read_dataset(g, w, "Pressure", dbl, f64, n, 1, true, s.pressure);
    read_dataset(g, w, "DivB", dbl, f64, n, 1, true, s.divb);
    read_dataset(g, w, "DivBError", dbl, f64, n, 1, true, s.divb_err);
    read_dataset(g, w, "InternalEnergy", dbl, f64, n, 1, true, s.internal_energy);
    read_dataset(g, w, "Psi", dbl, f64, n, 1, true, s.psi);
    read_dataset(g, w, "AlphaVisc", dbl, f64, n, 1, true, s.alpha_visc);
  }
  if (exists(file.get(), "", "Restart")) read_restart(file.get(), s, with_data);
  file.close("cannot close the file");
  return s;
}

}  // namespace

Snapshot read_snapshot(const std::string& path) {
  return read_guarded(path, [&] { return read_file(path, true); });
}

Snapshot read_snapshot_header(const std::string& path) {
  return read_guarded(path, [&] { return read_file(path, false); });
}

}  // namespace spmode
