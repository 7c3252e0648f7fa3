// HDF5 snapshot writer/reader (GADGET/GIZMO layout), HDF5 C API. Every return code is
// checked; writes go to "<path>.tmp" and are renamed into place only when complete.
//
// Integrity: every non-empty dataset is chunked with HDF5's Fletcher-32 filter (HDF5
// verifies it on every read, h5py included) and carries a CRC-32 attribute of its bytes,
// which also catches what Fletcher-32 cannot (it sums 16-bit words modulo 65535, so a word
// 0x0000 turned into 0xffff goes unseen). The restart scalars and the Case string carry a
// CRC-32 too; the 1.8+ format (libver bounds) checksums the superblock and object headers.
// Reading checks shapes, types and stored sizes before allocating, and turns HDF5's error
// stack into one line: truncated, damaged (which dataset, or metadata), or what is missing.
#include "spmode/io/snapshot.hpp"

#include "io/crc32.hpp"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <hdf5.h>

#include <algorithm>
#include <bit>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <new>
#include <optional>
#include <stdexcept>
#include <type_traits>
#include <utility>

namespace spmode {

namespace {

// The restart scalars, in a fixed order, as 8-byte little-endian numbers; CourantDt and
// PreviousDt count only where their dataset exists (a flag byte says which).
struct RestartScalars {
  double time = 0.0;
  std::int64_t dimension = 0, num_particles = 0, has_energy = 0;
  double step_size = 0.0;
  std::int64_t step_count = 0;
  std::optional<double> courant_dt, previous_dt;

  std::uint32_t crc() const {
    Crc32 c;
    c.add(time);
    c.add(dimension);
    c.add(num_particles);
    c.add(has_energy);
    c.add(step_size);
    c.add(step_count);
    for (const auto& x : {courant_dt, previous_dt}) {
      c.add(static_cast<unsigned char>(x ? 1 : 0));
      if (x) c.add(*x);
    }
    return c.value();
  }
};

// ---- Errors ------------------------------------------------------------------------

struct Failure : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// What HDF5's error stack says about the last failed call.
struct Hdf5Error {
  std::string innermost;  // the most specific description
  int sys_errno = 0;      // errno of a failed system call ("errno = 28" in a description)
  bool data_checksum = false;      // the Fletcher-32 filter found damaged data
  bool metadata_checksum = false;  // a superblock, object header or index checksum failed
  bool truncated = false;
  unsigned long long eof = 0, stored_eof = 0;  // file size, and the size it should have
};

herr_t collect_error(unsigned n, const H5E_error2_t* e, void* data) {
  auto& out = *static_cast<Hdf5Error*>(data);
  const std::string desc = e->desc ? e->desc : "";
  if (n == 0) out.innermost = desc;
  if (desc.find("Fletcher32") != std::string::npos)
    out.data_checksum = true;
  else if (desc.find("checksum") != std::string::npos)
    out.metadata_checksum = true;
  if (e->min_num == H5E_TRUNCATED) {
    // "truncated file: eof = X, sblock->base_addr = B, stored_eof = Y"
    const auto eof = desc.find("eof = "), stored = desc.find("stored_eof = ");
    if (eof != std::string::npos && stored != std::string::npos) {
      out.truncated = true;
      out.eof = std::strtoull(desc.c_str() + eof + 6, nullptr, 10);
      out.stored_eof = std::strtoull(desc.c_str() + stored + 13, nullptr, 10);
    }
  }
  if (const auto at = desc.find("errno = "); at != std::string::npos && out.sys_errno == 0)
    out.sys_errno = std::atoi(desc.c_str() + at + 8);
  return 0;
}

std::string system_error_text(int err) {
  std::string text = std::strerror(err);
  if (err == ENOSPC) text += " (the disk is full)";
  if (err == EDQUOT) text += " (the disk quota is exceeded)";
  if (err == EFBIG) text += " (the file size limit is reached)";
  return text;
}

// One line, at most ~300 characters, of an HDF5 description.
std::string one_line(std::string text) {
  std::replace_if(text.begin(), text.end(), [](char c) { return c == '\n' || c == '\r'; }, ' ');
  if (text.size() > 300) text = text.substr(0, 300) + "...";
  return text;
}

// Whether a read_snapshot is under way: then an error HDF5 describes only in its own words
// (an address past the end of the file, a bad version number) comes from damage, mostly.
thread_local bool reading = false;

std::string describe(const Hdf5Error& e) {
  if (e.data_checksum) return "checksum mismatch: the file is damaged";
  if (e.truncated)
    return "the file is truncated (" + std::to_string(e.eof) + " of " +
           std::to_string(e.stored_eof) + " bytes)";
  if (e.metadata_checksum) return "metadata checksum mismatch: the file is damaged";
  if (e.sys_errno != 0) return system_error_text(e.sys_errno);
  if (!e.innermost.empty())
    return "HDF5: " + one_line(e.innermost) + (reading ? " (is the file damaged?)" : "");
  return "";
}

Hdf5Error current_error() {
  Hdf5Error e;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_UPWARD, collect_error, &e);
  return e;
}

// ---- HDF5's lifetime ---------------------------------------------------------------
// HDF5 closes the ids still open when the process exits. After a failed H5Fclose (or
// H5Dclose) HDF5 1.10 has freed the object but kept its id, and closing that id again at
// exit crashes: a snapshot that failed on a full disk ended the program with SIGSEGV. So
// the library's own exit handler is not installed (H5dont_atexit, which must come before
// the first HDF5 call: hence a static initialiser) and ours terminates the library only if
// no close failed; otherwise the process leaves it to the system. Error printing stays off
// at exit, where nobody could act on it.

bool close_failed = false;

void terminate_hdf5() {
  if (close_failed) return;
  H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr);
  H5close();
}

struct Hdf5Lifetime {
  Hdf5Lifetime() {
    H5dont_atexit();
    std::atexit(terminate_hdf5);
  }
};
const Hdf5Lifetime hdf5_lifetime;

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

// ---- The file being written ----------------------------------------------------------
// Once a write has failed (a full disk, mostly), nothing more of the file matters, but
// HDF5 still writes metadata when its objects are closed, and a close that fails leaves a
// dangling id (above). So the first failure moves the file's descriptor onto an anonymous
// in-memory file (memfd), where those writes succeed and the closes with them; the .tmp
// file, whose last descriptor that was, is then only removed. Without memfd the .tmp file
// is cut to 0 bytes instead, which frees its space for the closing writes.

struct WriteTarget {
  int* fd = nullptr;  // the sec2 driver's descriptor of the .tmp file
  bool detached = false;
  void detach() {
    if (detached || fd == nullptr) return;
    detached = true;
    const int spare = ::memfd_create("spmode-abandoned-snapshot", MFD_CLOEXEC);
    if (spare >= 0 && ::dup2(spare, *fd) >= 0) {
      ::close(spare);
      return;
    }
    if (spare >= 0) ::close(spare);
    if (::ftruncate(*fd, 0) != 0) {
      // Nothing more to free; the closes may fail, which close_failed then covers.
    }
  }
};
thread_local WriteTarget* writing = nullptr;

// Throws a Failure for a failed HDF5 call: `what`, then what the error stack says.
[[noreturn]] void raise(const std::string& what) {
  const std::string reason = describe(current_error());
  if (writing != nullptr) writing->detach();
  throw Failure(what + (reason.empty() ? "" : ": " + reason));
}

void check(herr_t status, const std::string& what) {
  if (status < 0) raise(what);
}

// An owned HDF5 identifier; close() reports failure, the destructor closes quietly.
class Handle {
 public:
  using Closer = herr_t (*)(hid_t);
  Handle(hid_t id, Closer closer, const std::string& what) : id_(id), closer_(closer) {
    if (id_ < 0) raise(what);
  }
  ~Handle() {
    if (id_ >= 0 && closer_(id_) < 0) close_failed = true;
  }
  Handle(const Handle&) = delete;
  Handle& operator=(const Handle&) = delete;
  Handle(Handle&& o) noexcept : id_(std::exchange(o.id_, -1)), closer_(o.closer_) {}

  hid_t get() const { return id_; }
  void close(const std::string& what) {
    const hid_t id = std::exchange(id_, -1);
    if (closer_(id) < 0) {
      close_failed = true;
      raise(what);
    }
  }

 private:
  hid_t id_;
  Closer closer_;
};

// ---- Writing -----------------------------------------------------------------------

// Chunks of whole rows, about 1 MiB each: large enough for fast I/O, small enough that
// one damaged chunk is a small part of a big dataset.
constexpr std::size_t kChunkBytes = std::size_t{1} << 20;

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
void crc_attribute(hid_t loc, const std::string& name, std::uint32_t crc) {
  attribute(loc, name, H5T_STD_U32LE, H5T_NATIVE_UINT32, &crc, {});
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

// Writes dataset `where`/`name` of shape (rows) or (rows, columns) with its CRC32
// attribute, and returns it open (for more attributes). A non-empty dataset is chunked
// with the Fletcher-32 filter; an empty one is contiguous (chunks cannot exceed a zero
// extent, and there is nothing to protect). The chunk cache is off, so chunks reach the
// file inside H5Dwrite, where a failure is reported, not later inside H5Dclose.
template <class T>
Handle dataset(hid_t loc, const std::string& where, const char* name, hid_t file_type,
               hid_t mem_type, std::span<const T> data, std::size_t rows, std::size_t columns) {
  const std::string full = where + "/" + name;
  std::vector<hsize_t> dims{static_cast<hsize_t>(rows)};
  if (columns > 1) dims.push_back(columns);
  Handle sp = space(dims);
  Handle dcpl(H5Pcreate(H5P_DATASET_CREATE), H5Pclose, "cannot create dataset properties");
  Handle dapl(H5Pcreate(H5P_DATASET_ACCESS), H5Pclose, "cannot create dataset access properties");
  if (rows > 0) {
    const std::size_t row_bytes = std::max<std::size_t>(columns, 1) * sizeof(T);
    std::vector<hsize_t> chunk = dims;
    chunk[0] = std::clamp<std::size_t>(kChunkBytes / row_bytes, 1, rows);
    check(H5Pset_chunk(dcpl.get(), static_cast<int>(chunk.size()), chunk.data()),
          "cannot set the chunks of dataset " + full);
    check(H5Pset_fletcher32(dcpl.get()), "cannot set the checksum filter of dataset " + full);
    check(H5Pset_chunk_cache(dapl.get(), H5D_CHUNK_CACHE_NSLOTS_DEFAULT, 0,
                             H5D_CHUNK_CACHE_W0_DEFAULT),
          "cannot turn off the chunk cache of dataset " + full);
  }
  Handle set(H5Dcreate2(loc, name, file_type, sp.get(), H5P_DEFAULT, dcpl.get(), dapl.get()),
             H5Dclose, "cannot create dataset " + full);
  if (!data.empty())
    check(H5Dwrite(set.get(), mem_type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data.data()),
          "cannot write dataset " + full);
  crc_attribute(set.get(), "CRC32", crc_of(data));
  return set;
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
  if (n > 0x7fffffffu) throw Failure("more than 2^31 - 1 particles in one file");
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

// Strips the NUL padding a fixed-length string attribute reads back with.
std::string without_padding(std::string text) {
  text.erase(text.find_last_not_of('\0') + 1);
  return text;
}

void write_header(hid_t file, const Snapshot& s) {
  const std::size_t n = s.num_particles();
  Handle header = group(file, "Header");
  const hid_t h = header.get();
  std::array<int, 6> this_file{static_cast<int>(n), 0, 0, 0, 0, 0};
  std::array<unsigned, 6> total{static_cast<unsigned>(n & 0xffffffffu), 0, 0, 0, 0, 0};
  std::array<unsigned, 6> high{static_cast<unsigned>(static_cast<std::uint64_t>(n) >> 32), 0, 0,
                               0, 0, 0};
  std::array<double, 6> mass_table{};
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
  crc_attribute(h, "CaseCRC32", crc_of_text(without_padding(s.case_toml)));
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

void write_particles(hid_t file, const Snapshot& s) {
  const std::size_t n = s.num_particles();
  Handle gas = group(file, "PartType0");
  const hid_t g = gas.get();
  const std::string w = "/PartType0";
  const auto doubles = [&](const char* name, const std::vector<double>& v, std::size_t cols,
                           bool optional) {
    if (optional && v.empty()) return;
    dataset<double>(g, w, name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v, n, cols)
        .close("cannot close dataset " + w + "/" + name);
  };
  doubles("Coordinates", s.coordinates, 3, false);
  doubles("Velocities", s.velocities, 3, false);
  doubles("Masses", s.masses, 1, false);
  dataset<std::uint64_t>(g, w, "ParticleIDs", H5T_STD_U64LE, H5T_NATIVE_UINT64, s.ids, n, 1)
      .close("cannot close dataset /PartType0/ParticleIDs");
  doubles("SmoothingLength", s.smoothing_length, 1, true);
  doubles("Density", s.density, 1, true);
  doubles("MagneticField", s.magnetic_field, 3, true);
  doubles("Pressure", s.pressure, 1, true);
  doubles("DivB", s.divb, 1, true);
  doubles("DivBError", s.divb_err, 1, true);
  doubles("InternalEnergy", s.internal_energy, 1, true);
  gas.close("cannot close group /PartType0");
}

void write_restart(hid_t file, const Snapshot& s, const RestartArrays& r) {
  Handle restart = group(file, "Restart");
  const hid_t g = restart.get();
  const std::string w = "/Restart";
  RestartScalars scalars{s.restart_time,
                         s.state_layout.dim,
                         static_cast<std::int64_t>(s.state_layout.n),
                         s.state_layout.has_energy ? 1 : 0,
                         s.restart_dt,
                         static_cast<std::int64_t>(s.restart_step),
                         {},
                         {}};
  if (!r.derivative.empty()) scalars.courant_dt = s.restart_courant_dt;
  if (!r.previous_derivative.empty()) scalars.previous_dt = s.restart_previous_dt;
  {
    Handle set = dataset<double>(g, w, "State", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, r.state,
                                 r.state.size(), 1);
    const hid_t d = set.get();
    attribute(d, "Time", scalars.time);
    attribute(d, "Dimension", static_cast<int>(scalars.dimension));
    attribute(d, "NumParticles", static_cast<long long>(scalars.num_particles));
    attribute(d, "HasEnergy", static_cast<int>(scalars.has_energy));
    attribute(d, "StepSize", scalars.step_size);
    attribute(d, "StepCount", static_cast<long long>(scalars.step_count));
    crc_attribute(d, "RestartCRC32", scalars.crc());
    set.close("cannot close dataset /Restart/State");
  }
  if (!r.derivative.empty()) {
    Handle set = dataset<double>(g, w, "Derivative", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                 r.derivative, r.derivative.size(), 1);
    attribute(set.get(), "CourantDt", s.restart_courant_dt);
    set.close("cannot close dataset /Restart/Derivative");
  }
  if (!r.previous_derivative.empty()) {
    Handle set = dataset<double>(g, w, "PreviousDerivative", H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE,
                                 r.previous_derivative, r.previous_derivative.size(), 1);
    attribute(set.get(), "PreviousDt", s.restart_previous_dt);
    set.close("cannot close dataset /Restart/PreviousDerivative");
  }
  restart.close("cannot close group /Restart");
}

// Makes the file's bytes durable before it is renamed into place; a disk that fills up or
// fails only now (delayed allocation, network file systems) is reported here.
void sync_file(const std::string& file_name) {
  const int fd = ::open(file_name.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw Failure("cannot reopen the file to sync it: " + system_error_text(errno));
  const int status = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (status != 0) throw Failure("cannot sync the file: " + system_error_text(err));
}

void write_file(const std::string& file_name, const Snapshot& s, const RestartArrays& r) {
  Handle fapl(H5Pcreate(H5P_FILE_ACCESS), H5Pclose, "cannot create file access properties");
  // 1.8 format or later: allows attributes above 64 KiB (a long Case) in dense storage,
  // and checksums the superblock, object headers and chunk indexes.
  check(H5Pset_libver_bounds(fapl.get(), H5F_LIBVER_V18, H5F_LIBVER_LATEST),
        "cannot set the file format version");
  check(H5Pset_fapl_sec2(fapl.get()), "cannot select the POSIX file driver");
  Handle file(H5Fcreate(file_name.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, fapl.get()), H5Fclose,
              "cannot create the file");
  WriteTarget target;
  void* fd = nullptr;
  check(H5Fget_vfd_handle(file.get(), fapl.get(), &fd), "cannot get the file descriptor");
  target.fd = static_cast<int*>(fd);
  struct Guard {
    explicit Guard(WriteTarget* t) { writing = t; }
    ~Guard() { writing = nullptr; }
    Guard(const Guard&) = delete;
    Guard& operator=(const Guard&) = delete;
  } guard(&target);

  write_header(file.get(), s);
  write_particles(file.get(), s);
  if (!r.state.empty()) write_restart(file.get(), s, r);
  check(H5Fflush(file.get(), H5F_SCOPE_LOCAL), "cannot flush the file");
  file.close("cannot close the file");
  fapl.close("cannot close file access properties");
}

// ---- Reading -----------------------------------------------------------------------

// Whether `where`/`name` exists; a link into another file (external or user-defined) is
// refused, since following it would open a file the snapshot does not contain.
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

bool has_attribute(hid_t loc, const std::string& where, const char* name) {
  const htri_t e = H5Aexists(loc, name);
  if (e < 0) raise("cannot look up attribute " + where + "/" + name);
  return e > 0;
}

// The number of values of an open attribute.
hssize_t attribute_points(hid_t attr, const std::string& name) {
  Handle sp(H5Aget_space(attr), H5Sclose, "cannot get the space of attribute " + name);
  const hssize_t points = H5Sget_simple_extent_npoints(sp.get());
  if (points < 0) raise("cannot count the values of attribute " + name);
  return points;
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

// A CRC32-style attribute: a scalar unsigned 32-bit integer, as write_snapshot writes it.
// Absent, or of another type (another code's attribute of the same name): nothing.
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

// Refuses a dataset whose data cannot be what its shape says before anything is allocated
// for it: data in other files (external storage, virtual datasets), chunks larger than
// both the dataset and 64 MiB, or fewer stored bytes than the data needs (a damaged or
// hostile file could otherwise claim 2^31 rows in a few bytes). Compressed chunks may
// hold up to 1100 times their size (deflate's limit is about 1032).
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
  Handle sp(H5Dget_space(set.get()), H5Sclose, "cannot get the space of dataset " + full);
  const int rank = H5Sget_simple_extent_ndims(sp.get());
  if (rank < 0) raise("cannot get the rank of dataset " + full);
  std::vector<hsize_t> dims(static_cast<std::size_t>(rank));
  if (H5Sget_simple_extent_dims(sp.get(), dims.data(), nullptr) < 0)
    raise("cannot get the shape of dataset " + full);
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

void read_restart(hid_t file, Snapshot& s) {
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
  s.restart_dt = scalars.step_size;
  s.restart_step = static_cast<long>(scalars.step_count);
  s.restart_courant_dt = scalars.courant_dt.value_or(0.0);
  s.restart_previous_dt = scalars.previous_dt.value_or(0.0);
  const std::size_t size = s.state_layout.size();
  const hid_t dbl = H5T_NATIVE_DOUBLE, f64 = H5T_IEEE_F64LE;
  read_dataset(g, w, "State", dbl, f64, size, 1, false, s.solver_state);
  read_dataset(g, w, "Derivative", dbl, f64, size, 1, true, s.restart_derivative);
  read_dataset(g, w, "PreviousDerivative", dbl, f64, size, 1, true, s.restart_previous_derivative);
}

Snapshot read_file(const std::string& path) {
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
    } else {
      const double box = read_double(h, w, "BoxSize");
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
  {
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
  }
  if (exists(file.get(), "", "Restart")) read_restart(file.get(), s);
  file.close("cannot close the file");
  return s;
}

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
    sync_file(tmp);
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
  const auto error = [&](const std::string& why) {
    return std::runtime_error("snapshot " + path + ": " + why);
  };
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw error(errno == ENOENT ? "no such file" : "cannot inspect the file: " + system_error_text(errno));
  if (S_ISDIR(st.st_mode)) throw error("is a directory, not a snapshot file");
  if (!S_ISREG(st.st_mode)) throw error("is not a regular file");
  if (st.st_size == 0) throw error("the file is empty (0 bytes)");
  QuietHdf5 quiet;
  const htri_t is_hdf5 = H5Fis_hdf5(path.c_str());
  if (is_hdf5 < 0) {
    const std::string reason = describe(current_error());
    throw error("cannot open the file" + (reason.empty() ? "" : ": " + reason));
  }
  if (is_hdf5 == 0) throw error(not_hdf5_reason(path, static_cast<std::uintmax_t>(st.st_size)));
  struct Reading {
    Reading() { reading = true; }
    ~Reading() { reading = false; }
    Reading(const Reading&) = delete;
    Reading& operator=(const Reading&) = delete;
  } flag;
  try {
    return read_file(path);
  } catch (const Failure& e) {
    throw error(e.what());
  } catch (const std::bad_alloc&) {
    throw error("out of memory while reading");
  } catch (const std::length_error& e) {
    throw error(std::string("a size out of range: ") + e.what());
  }
}

std::string snapshot_name(const std::string& dir, int index) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "snap_%04d.h5", index);
  if (dir.empty()) return buf;
  return dir + (dir.back() == '/' ? "" : "/") + buf;
}

}  // namespace spmode
