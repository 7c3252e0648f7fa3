// HDF5 snapshot writer/reader (GADGET/GIZMO layout), HDF5 C API. Every return code is
// checked; writes go to "<path>.tmp" and are renamed into place only when complete.
#include "spmode/snapshot.hpp"

#include <hdf5.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <stdexcept>
#include <utility>

namespace spmode {

namespace {

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Turns off HDF5's own error printing while we handle errors ourselves; restores it.
class QuietHdf5 {
 public:
  QuietHdf5() {
    H5Eget_auto2(H5E_DEFAULT, &func_, &data_);
    H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  }
  ~QuietHdf5() { H5Eset_auto2(H5E_DEFAULT, func_, data_); }
  QuietHdf5(const QuietHdf5&) = delete;
  QuietHdf5& operator=(const QuietHdf5&) = delete;

 private:
  H5E_auto2_t func_ = nullptr;
  void* data_ = nullptr;
};

// An owned HDF5 identifier; close() reports failure, the destructor closes quietly.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle(hid_t id, Closer closer, const std::string& what) : id_(id), closer_(closer) {
    if (id_ < 0) throw Failure(what);
  }
  ~Handle() {
    if (id_ >= 0) closer_(id_);
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}

  hid_t get() const { return id_; }
  void close(const std::string& what) {
    const hid_t id = std::exchange(id_, -1);
    if (closer_(id) < 0) throw Failure(what);
  }

 private:
  hid_t id_;
  Closer closer_;
};

void check(herr_t status, const std::string& what) {
  if (status < 0) throw Failure(what);
}

Handle space(const std::vector<hsize_t>& dims) {
  if (dims.empty()) return Handle(H5Screate(H5S_SCALAR), H5Sclose, "cannot create a dataspace");
  return Handle(H5Screate_simple(static_cast<int>(dims.size()), dims.data(), nullptr), H5Sclose,
                "cannot create a dataspace");
}

Handle group(hid_t loc, const char* name) {
  return Handle(H5Gcreate2(loc, name, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), H5Gclose,
                std::string("cannot create group ") + name);
}

void attribute(hid_t loc, const std::string& name, hid_t file_type, hid_t mem_type,
               const void* data, const std::vector<hsize_t>& dims) {
  Handle sp = space(dims);
  Handle attr(H5Acreate2(loc, name.c_str(), file_type, sp.get(), H5P_DEFAULT, H5P_DEFAULT),
              H5Aclose, "cannot create attribute " + name);
  check(H5Awrite(attr.get(), mem_type, data), "cannot write attribute " + name);
  attr.close("cannot close attribute " + name);
}

void attribute(hid_t loc, const std::string& name, double x) {
  attribute(loc, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, &x, {});
}
void attribute(hid_t loc, const std::string& name, int x) {
  attribute(loc, name, H5T_STD_I32LE, H5T_NATIVE_INT, &x, {});
}
void attribute(hid_t loc, const std::string& name, long long x) {
  attribute(loc, name, H5T_STD_I64LE, H5T_NATIVE_LLONG, &x, {});
}

// A fixed-length string (null padded, exact length); h5py reads it as bytes.
void attribute(hid_t loc, const std::string& name, const std::string& text) {
  Handle type(H5Tcopy(H5T_C_S1), H5Tclose, "cannot copy the string type");
  const std::string stored = text.empty() ? std::string(1, '\0') : text;
  check(H5Tset_size(type.get(), stored.size()), "cannot size string attribute " + name);
  check(H5Tset_strpad(type.get(), H5T_STR_NULLPAD), "cannot pad string attribute " + name);
  check(H5Tset_cset(type.get(), H5T_CSET_UTF8), "cannot set string attribute charset " + name);
  attribute(loc, name, type.get(), type.get(), stored.data(), {});
}

template <class T>
void dataset(hid_t loc, const std::string& name, hid_t file_type, hid_t mem_type,
             const std::vector<T>& data, std::size_t n, std::size_t columns) {
  std::vector<hsize_t> dims{static_cast<hsize_t>(n)};
  if (columns > 1) dims.push_back(columns);
  Handle sp = space(dims);
  Handle set(H5Dcreate2(loc, name.c_str(), file_type, sp.get(), H5P_DEFAULT, H5P_DEFAULT,
                        H5P_DEFAULT),
             H5Dclose, "cannot create dataset " + name);
  if (!data.empty())
    check(H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
          "cannot write dataset " + name);
  set.close("cannot close dataset " + name);
}

void check_size(const std::vector<double>& v, std::size_t expected, const char* name,
                bool optional) {
  if (optional && v.empty()) return;
  if (v.size() != expected)
    throw Failure(std::string(name) + " has " + std::to_string(v.size()) + " values, expected " +
                  std::to_string(expected) + (optional ? " (or none)" : ""));
}

void validate(const Snapshot& s, const RestartArrays& r) {
  const std::size_t n = s.num_particles();
  if (s.dim < 1 || s.dim > 3) throw Failure("dim = " + std::to_string(s.dim) + " is not 1, 2 or 3");
  check_size(s.coordinates, 3 * n, "coordinates", false);
  check_size(s.velocities, 3 * n, "velocities", false);
  if (s.ids.size() != n)
    throw Failure("ids has " + std::to_string(s.ids.size()) + " values, expected " +
                  std::to_string(n));
  check_size(s.smoothing_length, n, "smoothing_length", true);
  check_size(s.density, n, "density", true);
  check_size(s.magnetic_field, 3 * n, "magnetic_field", true);
  check_size(s.pressure, n, "pressure", true);
  check_size(s.divb, n, "divb", true);
  check_size(s.divb_err, n, "divb_err", true);
  check_size(s.internal_energy, n, "internal_energy", true);
  if (!r.state.empty() && r.state.size() != s.state_layout.size())
    throw Failure("solver_state has " + std::to_string(r.state.size()) +
                  " values but its layout (dim " + std::to_string(s.state_layout.dim) + ", n " +
                  std::to_string(s.state_layout.n) + ") needs " +
                  std::to_string(s.state_layout.size()));
  for (const auto& [v, name] : {std::pair{r.derivative, "restart_derivative"},
                                std::pair{r.previous_derivative, "restart_previous_derivative"}})
    if (!v.empty() && v.size() != r.state.size())
      throw Failure(std::string(name) + " has " + std::to_string(v.size()) + " values, the state " +
                    std::to_string(r.state.size()));
}

void write_file(const std::string& file_name, const Snapshot& s, const RestartArrays& r) {
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file access properties");
  // 1.8 format or later: allows attributes above 64 KiB (a long Case) in dense storage.
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST),
        "cannot set the file format version");
  Handle file(H5Fcreate(file_name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose,
              "cannot create the file (does the directory exist and is it writable?)");
  const std::size_t n = s.num_particles();
  {
    Handle header = group(file.get(), "Header");
    const hid_t h = header.get();
    std::array<int, 6> this_file{static_cast<int>(n), 0, 0, 0, 0, 0};
    std::array<unsigned, 6> total{static_cast<unsigned>(n & 0xffffffffu), 0, 0, 0, 0, 0};
    std::array<unsigned, 6> high{static_cast<unsigned>(static_cast<std::uint64_t>(n) >> 32), 0, 0,
                                 0, 0, 0};
    std::array<double, 6> mass_table{};
    if (n > 0x7fffffffu) throw Failure("more than 2^31 - 1 particles in one file");
    attribute(h, "NumPart_ThisFile", H5T_STD_I32LE, H5T_NATIVE_INT, this_file.data(), {6});
    attribute(h, "NumPart_Total", H5T_STD_U32LE, H5T_NATIVE_UINT, total.data(), {6});
    attribute(h, "NumPart_Total_HighWord", H5T_STD_U32LE, H5T_NATIVE_UINT, high.data(), {6});
    attribute(h, "MassTable", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, mass_table.data(), {6});
    attribute(h, "Time", s.time);
    attribute(h, "Redshift", 0.0);
    attribute(h, "BoxSize", s.box_size[0]);
    attribute(h, "NumFilesPerSnapshot", 1);
    attribute(h, "Omega0", 0.0);
    attribute(h, "OmegaLambda", 0.0);
    attribute(h, "HubbleParam", 1.0);
    for (const char* flag : {"Flag_Sfr", "Flag_Cooling", "Flag_StellarAge", "Flag_Metals",
                             "Flag_Feedback"})
      attribute(h, flag, 0);
    attribute(h, "Flag_DoublePrecision", 1);
    attribute(h, "Dimension", s.dim);
    attribute(h, "BoxSizeVector", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s.box_size.data(), {3});
    attribute(h, "BoxMin", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, s.box_min.data(), {3});
    std::array<int, 3> periodic{s.periodic[0], s.periodic[1], s.periodic[2]};
    attribute(h, "Periodic", H5T_STD_I32LE, H5T_NATIVE_INT, periodic.data(), {3});
    attribute(h, "Case", s.case_toml);
    {
      Handle stats = group(h, "SolverStats");
      for (const auto& [name, value] : s.stats) attribute(stats.get(), name, value);
      stats.close("cannot close group /Header/SolverStats");
    }
    {
      Handle info = group(h, "RunInfo");
      for (const auto& [name, value] : s.string_attrs) attribute(info.get(), name, value);
      info.close("cannot close group /Header/RunInfo");
    }
    header.close("cannot close group /Header");
  }
  {
    Handle gas = group(file.get(), "PartType0");
    const hid_t g = gas.get();
    const auto doubles = [&](const char* name, const std::vector<double>& v, std::size_t cols,
                             bool optional) {
      if (optional && v.empty()) return;
      dataset(g, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, n, cols);
    };
    doubles("Coordinates", s.coordinates, 3, false);
    doubles("Velocities", s.velocities, 3, false);
    doubles("Masses", s.masses, 1, false);
    dataset(g, "ParticleIDs", H5T_STD_U64LE, H5T_NATIVE_UINT64, s.ids, n, 1);
    doubles("SmoothingLength", s.smoothing_length, 1, true);
    doubles("Density", s.density, 1, true);
    doubles("MagneticField", s.magnetic_field, 3, true);
    doubles("Pressure", s.pressure, 1, true);
    doubles("DivB", s.divb, 1, true);
    doubles("DivBError", s.divb_err, 1, true);
    doubles("InternalEnergy", s.internal_energy, 1, true);
    gas.close("cannot close group /PartType0");
  }
  if (!r.state.empty()) {
    Handle restart = group(file.get(), "Restart");
    {
      std::vector<hsize_t> dims{r.state.size()};
      Handle sp = space(dims);
      Handle set(H5Dcreate2(restart.get(), "State", H5T_IEEE_F64LE, sp.get(), H5P_DEFAULT,
                            H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose, "cannot create dataset /Restart/State");
      check(H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                     r.state.data()),
            "cannot write dataset /Restart/State");
      const hid_t d = set.get();
      attribute(d, "Time", s.restart_time);
      attribute(d, "Dimension", s.state_layout.dim);
      attribute(d, "NumParticles", static_cast<long long>(s.state_layout.n));
      attribute(d, "HasEnergy", s.state_layout.has_energy ? 1 : 0);
      attribute(d, "StepSize", s.restart_dt);
      attribute(d, "StepCount", static_cast<long long>(s.restart_step));
      set.close("cannot close dataset /Restart/State");
    }
    if (!r.derivative.empty()) {
      std::vector<hsize_t> dims{r.derivative.size()};
      Handle sp = space(dims);
      Handle set(H5Dcreate2(restart.get(), "Derivative", H5T_IEEE_F64LE, sp.get(), H5P_DEFAULT,
                            H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose, "cannot create dataset /Restart/Derivative");
      check(H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                     r.derivative.data()),
            "cannot write dataset /Restart/Derivative");
      attribute(set.get(), "CourantDt", s.restart_courant_dt);
      set.close("cannot close dataset /Restart/Derivative");
    }
    if (!r.previous_derivative.empty()) {
      std::vector<hsize_t> dims{r.previous_derivative.size()};
      Handle sp = space(dims);
      Handle set(H5Dcreate2(restart.get(), "PreviousDerivative", H5T_IEEE_F64LE, sp.get(), H5P_DEFAULT,
                            H5P_DEFAULT, H5P_DEFAULT),
                 H5Dclose, "cannot create dataset /Restart/PreviousDerivative");
      check(H5Dwrite(set.get(), H5T_NATIVE_DOUBLE, H5S_ALL, H5S_ALL, H5P_DEFAULT,
                     r.previous_derivative.data()),
            "cannot write dataset /Restart/PreviousDerivative");
      attribute(set.get(), "PreviousDt", s.restart_previous_dt);
      set.close("cannot close dataset /Restart/PreviousDerivative");
    }
    restart.close("cannot close group /Restart");
  }
  check(H5Fflush(file.get(), H5F_SCOPE_LOCAL), "cannot flush the file");
  file.close("cannot close the file");
  fapl.close("cannot close file access properties");
}

// ---- Reading ----------------------------------------------------------------------

bool exists(hid_t loc, const char* name) {
  const htri_t e = H5Lexists(loc, name, H5P_DEFAULT);
  if (e < 0) throw Failure(std::string("cannot look up ") + name);
  return e > 0;
}

bool has_attribute(hid_t loc, const char* name) {
  const htri_t e = H5Aexists(loc, name);
  if (e < 0) throw Failure(std::string("cannot look up attribute ") + name);
  return e > 0;
}

// Reads an attribute of `count` elements (1 for a scalar) as mem_type.
void read_attribute(hid_t loc, const std::string& where, const char* name, hid_t mem_type,
                    void* out, hssize_t count) {
  if (!has_attribute(loc, name)) throw Failure("attribute " + where + "/" + name + " is missing");
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, "cannot open attribute " + std::string(name));
  Handle sp(H5Aget_space(attr.get()), H5Sclose, "cannot get the space of attribute " + std::string(name));
  const hssize_t points = H5Sget_simple_extent_npoints(sp.get());
  if (points != count)
    throw Failure("attribute " + where + "/" + name + " has " + std::to_string(points) +
                  " values, expected " + std::to_string(count));
  check(H5Aread(attr.get(), mem_type, out), "cannot read attribute " + where + "/" + name);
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
  const htri_t variable = H5Tis_variable_str(type.get());
  if (variable < 0) throw Failure("cannot inspect the string type of attribute " + name);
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
  if (size == 0) throw Failure("cannot get the size of attribute " + name);
  std::string buffer(size, '\0');
  check(H5Aread(attr_id, type.get(), buffer.data()), "cannot read attribute " + name);
  buffer.erase(buffer.find_last_not_of('\0') + 1);  // strip the padding
  return buffer;
}

std::string read_named_string(hid_t loc, const char* name) {
  Handle attr(H5Aopen(loc, name, H5P_DEFAULT), H5Aclose, "cannot open attribute " + std::string(name));
  return read_string(attr.get(), std::string(name));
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
    if (len < 0) throw Failure("cannot get an attribute name in " + where);
    std::string name(static_cast<std::size_t>(len) + 1, '\0');
    check(static_cast<herr_t>(H5Aget_name(attr.get(), name.size(), name.data())),
          "cannot get an attribute name in " + where);
    name.resize(static_cast<std::size_t>(len));
    f(attr.get(), name);
  }
}

// Reads dataset `name` of shape (rows) or (rows, columns) into out (cleared if absent and
// optional).
template <class T>
void read_dataset(hid_t loc, const std::string& where, const char* name, hid_t mem_type,
                  std::size_t rows, std::size_t columns, bool optional, std::vector<T>& out) {
  out.clear();
  if (!exists(loc, name)) {
    if (optional) return;
    throw Failure("dataset " + where + "/" + name + " is missing");
  }
  const std::string full = where + "/" + name;
  Handle set(H5Dopen2(loc, name, H5P_DEFAULT), H5Dclose, "cannot open dataset " + full);
  Handle sp(H5Dget_space(set.get()), H5Sclose, "cannot get the space of dataset " + full);
  const int rank = H5Sget_simple_extent_ndims(sp.get());
  if (rank < 0) throw Failure("cannot get the rank of dataset " + full);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (H5Sget_simple_extent_dims(sp.get(), dims.data(), nullptr) < 0)
    throw Failure("cannot get the shape of dataset " + full);
  const bool shape_ok = columns > 1 ? (rank == 2 && dims[0] == rows && dims[1] == columns)
                                    : (rank == 1 && dims[0] == rows);
  if (!shape_ok) {
    std::string shape, expected = std::to_string(rows);
    for (auto d : dims) {
      if (!shape.empty()) shape += 'x';
      shape += std::to_string(d);
    }
    if (columns > 1) expected += 'x' + std::to_string(columns);
    throw Failure("dataset " + full + " has shape " + (shape.empty() ? "scalar" : shape) +
                  ", expected " + expected);
  }
  out.resize(rows * std::max<std::size_t>(columns, 1));
  if (!out.empty())
    check(H5Dread(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, out.data()),
          "cannot read dataset " + full);
}

Snapshot read_file(const std::string& path) {
  Handle file(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose, "cannot open the file");
  Snapshot s;
  std::size_t n = 0;
  {
    if (!exists(file.get(), "Header")) throw Failure("group /Header is missing");
    Handle header(H5Gopen2(file.get(), "Header", H5P_DEFAULT), H5Gclose, "cannot open /Header");
    const hid_t h = header.get();
    std::array<int, 6> counts{};
    read_attribute(h, "/Header", "NumPart_ThisFile", H5T_NATIVE_INT, counts.data(), 6);
    if (counts[0] < 0) throw Failure("/Header/NumPart_ThisFile[0] is negative");
    n = static_cast<std::size_t>(counts[0]);
    s.time = read_double(h, "/Header", "Time");
    s.dim = has_attribute(h, "Dimension") ? static_cast<int>(read_integer(h, "/Header", "Dimension")) : 3;
    if (s.dim < 1 || s.dim > 3)
      throw Failure("/Header/Dimension = " + std::to_string(s.dim) + " is not 1, 2 or 3");
    if (has_attribute(h, "BoxSizeVector")) {
      read_attribute(h, "/Header", "BoxSizeVector", H5T_NATIVE_DOUBLE, s.box_size.data(), 3);
    } else {
      const double box = read_double(h, "/Header", "BoxSize");
      s.box_size = {box, box, box};
    }
    if (has_attribute(h, "BoxMin"))
      read_attribute(h, "/Header", "BoxMin", H5T_NATIVE_DOUBLE, s.box_min.data(), 3);
    s.periodic = {true, true, true};
    if (has_attribute(h, "Periodic")) {
      std::array<int, 3> periodic{};
      read_attribute(h, "/Header", "Periodic", H5T_NATIVE_INT, periodic.data(), 3);
      for (int d = 0; d < 3; ++d) s.periodic[d] = periodic[d] != 0;
    }
    if (has_attribute(h, "Case")) s.case_toml = read_named_string(h, "Case");
    if (exists(h, "SolverStats")) {
      Handle stats(H5Gopen2(h, "SolverStats", H5P_DEFAULT), H5Gclose,
                   "cannot open /Header/SolverStats");
      for_each_attribute(stats.get(), "/Header/SolverStats", [&](hid_t attr, const std::string& name) {
        double x = 0.0;
        check(H5Aread(attr, H5T_NATIVE_DOUBLE, &x), "cannot read /Header/SolverStats/" + name);
        s.stats[name] = x;
      });
    }
    if (exists(h, "RunInfo")) {
      Handle info(H5Gopen2(h, "RunInfo", H5P_DEFAULT), H5Gclose, "cannot open /Header/RunInfo");
      for_each_attribute(info.get(), "/Header/RunInfo", [&](hid_t attr, const std::string& name) {
        s.string_attrs[name] = read_string(attr, "/Header/RunInfo/" + name);
      });
    }
  }
  {
    if (!exists(file.get(), "PartType0")) throw Failure("group /PartType0 is missing");
    Handle gas(H5Gopen2(file.get(), "PartType0", H5P_DEFAULT), H5Gclose, "cannot open /PartType0");
    const hid_t g = gas.get();
    const std::string w = "/PartType0";
    const hid_t dbl = H5T_NATIVE_DOUBLE;
    read_dataset(g, w, "Coordinates", dbl, n, 3, false, s.coordinates);
    read_dataset(g, w, "Velocities", dbl, n, 3, false, s.velocities);
    read_dataset(g, w, "Masses", dbl, n, 1, false, s.masses);
    read_dataset(g, w, "ParticleIDs", H5T_NATIVE_UINT64, n, 1, false, s.ids);
    read_dataset(g, w, "SmoothingLength", dbl, n, 1, true, s.smoothing_length);
    read_dataset(g, w, "Density", dbl, n, 1, true, s.density);
    read_dataset(g, w, "MagneticField", dbl, n, 3, true, s.magnetic_field);
    read_dataset(g, w, "Pressure", dbl, n, 1, true, s.pressure);
    read_dataset(g, w, "DivB", dbl, n, 1, true, s.divb);
    read_dataset(g, w, "DivBError", dbl, n, 1, true, s.divb_err);
    read_dataset(g, w, "InternalEnergy", dbl, n, 1, true, s.internal_energy);
  }
  if (exists(file.get(), "Restart")) {
    Handle restart(H5Gopen2(file.get(), "Restart", H5P_DEFAULT), H5Gclose, "cannot open /Restart");
    Handle set(H5Dopen2(restart.get(), "State", H5P_DEFAULT), H5Dclose,
               "cannot open dataset /Restart/State");
    const hid_t d = set.get();
    const std::string w = "/Restart/State";
    s.restart_time = read_double(d, w, "Time");
    s.state_layout.dim = static_cast<int>(read_integer(d, w, "Dimension"));
    const long long count = read_integer(d, w, "NumParticles");
    if (count < 0) throw Failure("/Restart/State NumParticles is negative");
    s.state_layout.n = static_cast<std::size_t>(count);
    s.state_layout.has_energy = read_integer(d, w, "HasEnergy") != 0;
    s.restart_dt = read_double(d, w, "StepSize");
    s.restart_step = static_cast<long>(read_integer(d, w, "StepCount"));
    if (s.state_layout.dim < 1 || s.state_layout.dim > 3)
      throw Failure("/Restart/State Dimension is not 1, 2 or 3");
    read_dataset(restart.get(), "/Restart", "State", H5T_NATIVE_DOUBLE, s.state_layout.size(), 1,
                 false, s.solver_state);
    read_dataset(restart.get(), "/Restart", "Derivative", H5T_NATIVE_DOUBLE,
                 s.state_layout.size(), 1, true, s.restart_derivative);
    if (!s.restart_derivative.empty()) {
      Handle dset(H5Dopen2(restart.get(), "Derivative", H5P_DEFAULT), H5Dclose,
                  "cannot open dataset /Restart/Derivative");
      s.restart_courant_dt = read_double(dset.get(), "/Restart/Derivative", "CourantDt");
    }
    read_dataset(restart.get(), "/Restart", "PreviousDerivative", H5T_NATIVE_DOUBLE,
                 s.state_layout.size(), 1, true, s.restart_previous_derivative);
    if (!s.restart_previous_derivative.empty()) {
      Handle dset(H5Dopen2(restart.get(), "PreviousDerivative", H5P_DEFAULT), H5Dclose,
                  "cannot open dataset /Restart/PreviousDerivative");
      s.restart_previous_dt = read_double(dset.get(), "/Restart/PreviousDerivative", "PreviousDt");
    }
  }
  file.close("cannot close the file");
  return s;
}

}  // namespace

void write_snapshot(const std::string& path, const Snapshot& snapshot) {
  write_snapshot(path, snapshot,
                 {snapshot.solver_state, snapshot.restart_derivative, snapshot.restart_previous_derivative});
}

void write_snapshot(const std::string& path, const Snapshot& snapshot, const RestartArrays& restart) {
  const std::string tmp = path + ".tmp";
  QuietHdf5 quiet;
  try {
    validate(snapshot, restart);
    write_file(tmp, snapshot, restart);
    std::error_code ec;
    std::filesystem::rename(tmp, path, ec);
    if (ec) throw Failure("cannot rename " + tmp + " into place: " + ec.message());
  } catch (const Failure& e) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw std::runtime_error("snapshot " + path + ": " + e.what());
  } catch (...) {
    std::error_code ignored;
    std::filesystem::remove(tmp, ignored);
    throw;
  }
}

Snapshot read_snapshot(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec))
    throw std::runtime_error("snapshot " + path + ": no such file");
  QuietHdf5 quiet;
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 <= 0) throw std::runtime_error("snapshot " + path + ": not an HDF5 file");
  try {
    return read_file(path);
  } catch (const Failure& e) {
    throw std::runtime_error("snapshot " + path + ": " + e.what());
  }
}

std::string snapshot_name(const std::string& dir, int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "snap_%04d.h5", index);
  if (dir.empty()) return buf;
  return dir + (dir.back() == '/' ? "" : "/") + buf;
}

}  // namespace spmode
