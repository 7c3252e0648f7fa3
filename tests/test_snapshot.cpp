// HDF5 snapshots: exact round trip, atomic writes (no .tmp left, failures leave nothing),
// clear read errors, and the GADGET layout as an independent reader (h5py) sees it.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <string>

#include "spmode/snapshot.hpp"

using namespace spmode;
namespace fs = std::filesystem;

namespace {

// A fresh scratch directory, removed at the end of the test.
struct ScratchDir {
  fs::path path;
  ScratchDir() {
    path = fs::temp_directory_path() / ("spmode_test_snapshot_" + std::to_string(::getpid()));
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~ScratchDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
  std::string file(const std::string& name) const { return (path / name).string(); }
};

// Bitwise equality, so that NaN, -0.0 and the last bit all count.
bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}

// Values chosen to catch any lossy conversion: irrational-looking, tiny, huge, -0, NaN.
double awkward(std::size_t i, double salt) {
  return std::sin(1.0 + 0.37 * static_cast<double>(i) + salt) * std::pow(10.0, (i % 7) - 3.0);
}

Snapshot make_snapshot(std::size_t n) {
  Snapshot s;
  s.time = 0.1 + 1.0 / 3.0;
  s.dim = 2;
  s.box_size = {4.0, 2.0, 0.0};
  s.box_min = {-2.0, -1.0, 0.0};
  s.periodic = {true, false, true};
  const auto fill = [&](std::vector<double>& v, std::size_t count, double salt) {
    v.resize(count);
    for (std::size_t i = 0; i < count; ++i) v[i] = awkward(i, salt);
  };
  fill(s.coordinates, 3 * n, 0.1);
  for (std::size_t i = 0; i < n; ++i) s.coordinates[3 * i + 2] = 0.0;  // padding beyond dim
  fill(s.velocities, 3 * n, 0.2);
  fill(s.masses, n, 0.3);
  fill(s.smoothing_length, n, 0.4);
  fill(s.density, n, 0.5);
  fill(s.magnetic_field, 3 * n, 0.6);
  fill(s.pressure, n, 0.7);
  fill(s.divb, n, 0.8);
  fill(s.divb_err, n, 0.9);
  s.divb_err[0] = std::numeric_limits<double>::quiet_NaN();  // |B| = 0 gives 0/0
  s.divb[1] = -0.0;
  s.pressure[2] = std::numeric_limits<double>::denorm_min();
  fill(s.internal_energy, n, 1.0);
  for (std::size_t i = 0; i < n; ++i) s.ids.push_back((std::uint64_t{1} << 60) + 3 * i);
  s.case_toml = "[scene]\ndim = 2\n# a \"quoted\" comment, tabs\tand unicode: \xce\xbe = 0.5\n";
  s.stats = {{"steps", 1234.0}, {"rhs_evaluations", 7.5e6}, {"wall_seconds", 1.0 / 7.0}};
  s.string_attrs = {{"code", "spmode"}, {"scheme", "spm"}, {"empty", ""}};
  s.state_layout = StateLayout{2, n, true};
  fill(s.solver_state, s.state_layout.size(), 1.1);
  s.restart_time = s.time;
  s.restart_dt = 1e-3 / 3.0;
  s.restart_step = 4321;
  return s;
}

// A python3 that can import h5py ("" if none): the PATH one first, then the system one.
std::string python_with_h5py() {
  for (const char* py : {"python3", "/usr/bin/python3"}) {
    const std::string cmd = std::string(py) + " -c 'import h5py' >/dev/null 2>&1";
    if (std::system(cmd.c_str()) == 0) return py;
  }
  return "";
}

}  // namespace

TEST_CASE("snapshot: write then read gives back every value exactly") {
  ScratchDir dir;
  const Snapshot a = make_snapshot(7);
  const std::string path = snapshot_name(dir.path.string(), 3);
  write_snapshot(path, a);
  CHECK(fs::exists(path));
  CHECK_FALSE(fs::exists(path + ".tmp"));  // renamed into place, no temporary left

  const Snapshot b = read_snapshot(path);
  CHECK(b.num_particles() == 7);
  CHECK(b.time == a.time);
  CHECK(b.dim == a.dim);
  CHECK(b.box_size == a.box_size);
  CHECK(b.box_min == a.box_min);
  CHECK(b.periodic == a.periodic);
  CHECK(same_bits(b.coordinates, a.coordinates));
  CHECK(same_bits(b.velocities, a.velocities));
  CHECK(same_bits(b.masses, a.masses));
  CHECK(same_bits(b.smoothing_length, a.smoothing_length));
  CHECK(same_bits(b.density, a.density));
  CHECK(same_bits(b.magnetic_field, a.magnetic_field));
  CHECK(same_bits(b.pressure, a.pressure));
  CHECK(same_bits(b.divb, a.divb));
  CHECK(same_bits(b.divb_err, a.divb_err));
  CHECK(same_bits(b.internal_energy, a.internal_energy));
  CHECK(b.ids == a.ids);
  CHECK(b.case_toml == a.case_toml);
  CHECK(b.stats == a.stats);
  CHECK(b.string_attrs == a.string_attrs);
  CHECK(same_bits(b.solver_state, a.solver_state));
  CHECK(b.state_layout.dim == 2);
  CHECK(b.state_layout.n == 7);
  CHECK(b.state_layout.has_energy);
  CHECK(b.restart_time == a.restart_time);
  CHECK(b.restart_dt == a.restart_dt);
  CHECK(b.restart_step == a.restart_step);

  SUBCASE("overwriting an existing snapshot replaces it") {
    Snapshot c = make_snapshot(3);
    c.time = 9.0;
    write_snapshot(path, c);
    CHECK(read_snapshot(path).time == 9.0);
    CHECK(read_snapshot(path).num_particles() == 3);
  }
}

TEST_CASE("snapshot: optional fields may be absent") {
  ScratchDir dir;
  Snapshot a = make_snapshot(4);
  a.internal_energy.clear();
  a.divb.clear();
  a.divb_err.clear();
  a.solver_state.clear();
  a.stats.clear();
  a.case_toml.clear();
  const std::string path = dir.file("minimal.h5");
  write_snapshot(path, a);
  const Snapshot b = read_snapshot(path);
  CHECK(b.internal_energy.empty());
  CHECK(b.divb.empty());
  CHECK(b.solver_state.empty());
  CHECK(b.stats.empty());
  CHECK(b.case_toml.empty());
  CHECK(same_bits(b.density, a.density));

  SUBCASE("zero particles") {
    Snapshot z;
    z.dim = 1;
    z.box_size = {1.0, 0.0, 0.0};
    write_snapshot(dir.file("empty.h5"), z);
    CHECK(read_snapshot(dir.file("empty.h5")).num_particles() == 0);
  }
}

TEST_CASE("snapshot: a failed write throws and leaves nothing behind") {
  ScratchDir dir;
  SUBCASE("missing directory") {
    const std::string path = dir.file("no/such/dir/snap_0000.h5");
    try {
      write_snapshot(path, make_snapshot(3));
      FAIL("no error writing into a missing directory");
    } catch (const std::runtime_error& e) {
      CHECK(std::string(e.what()).find(path) != std::string::npos);
    }
    CHECK_FALSE(fs::exists(path));
    CHECK_FALSE(fs::exists(path + ".tmp"));
  }
  SUBCASE("inconsistent sizes keep the previous snapshot intact") {
    const std::string path = dir.file("snap.h5");
    write_snapshot(path, make_snapshot(5));
    Snapshot bad = make_snapshot(5);
    bad.density.pop_back();
    try {
      write_snapshot(path, bad);
      FAIL("no error for a short density array");
    } catch (const std::runtime_error& e) {
      const std::string msg = e.what();
      CHECK(msg.find("density has 4 values, expected 5") != std::string::npos);
    }
    CHECK_FALSE(fs::exists(path + ".tmp"));
    CHECK(read_snapshot(path).num_particles() == 5);
  }
  SUBCASE("a solver state that does not match its layout") {
    Snapshot bad = make_snapshot(5);
    bad.solver_state.push_back(1.0);
    CHECK_THROWS_WITH_AS(write_snapshot(dir.file("s.h5"), bad),
                         doctest::Contains("solver_state has 46 values but its layout (dim 2, n 5) needs 45"), std::runtime_error);
    CHECK(fs::is_empty(dir.path));
  }
}

TEST_CASE("snapshot: restart arrays borrowed from the caller are written in place of the snapshot's") {
  ScratchDir dir;
  Snapshot a = make_snapshot(5);
  const std::vector<double> state(a.state_layout.size(), 2.5), derivative(a.state_layout.size(), -0.75);
  a.solver_state.assign(state.size(), 9.0);  // ignored: the borrowed arrays are written
  const std::string path = dir.file("borrowed.h5");
  write_snapshot(path, a, {state, derivative, {}});
  const Snapshot b = read_snapshot(path);
  CHECK(same_bits(b.solver_state, state));
  CHECK(same_bits(b.restart_derivative, derivative));
  CHECK(b.restart_previous_derivative.empty());
  // A derivative that is not state-sized is refused by name, and nothing is written.
  const std::vector<double> short_derivative(state.size() - 1, 1.0);
  CHECK_THROWS_WITH_AS(write_snapshot(dir.file("bad.h5"), a, {state, {}, short_derivative}),
                       doctest::Contains("restart_previous_derivative has 44 values, the state 45"),
                       std::runtime_error);
  CHECK_FALSE(fs::exists(dir.file("bad.h5")));
  CHECK_FALSE(fs::exists(dir.file("bad.h5") + ".tmp"));
}

TEST_CASE("snapshot: read errors name the file and the problem") {
  ScratchDir dir;
  CHECK_THROWS_WITH_AS(read_snapshot(dir.file("absent.h5")), doctest::Contains("no such file"),
                       std::runtime_error);
  {
    std::ofstream(dir.file("text.h5")) << "not hdf5\n";
  }
  CHECK_THROWS_WITH_AS(read_snapshot(dir.file("text.h5")),
                       doctest::Contains("not an HDF5 file"), std::runtime_error);
}

TEST_CASE("snapshot: names are dir/snap_NNNN.h5") {
  CHECK(snapshot_name("out", 3) == "out/snap_0003.h5");
  CHECK(snapshot_name("out/", 42) == "out/snap_0042.h5");
  CHECK(snapshot_name("out", 12345) == "out/snap_12345.h5");
}

TEST_CASE("snapshot: h5py sees the GADGET layout") {
  const std::string py = python_with_h5py();
  if (py.empty()) {
    WARN_MESSAGE(false, "no python3 with h5py found: the h5py layout check did not run");
    return;
  }
  ScratchDir dir;
  const Snapshot a = make_snapshot(6);
  const std::string path = dir.file("snap_0001.h5");
  write_snapshot(path, a);
  char expected[64];
  std::snprintf(expected, sizeof expected, "%.17g", a.coordinates[3 * 2 + 1]);
  const std::string script =
      "import sys, h5py, numpy as np\n"
      "f = h5py.File(sys.argv[1], 'r')\n"
      "h = f['Header'].attrs\n"
      "n = 6\n"
      "assert h['NumPart_ThisFile'].dtype == np.int32 and list(h['NumPart_ThisFile']) == [n,0,0,0,0,0]\n"
      "assert h['NumPart_Total'].dtype == np.uint32 and h['NumPart_Total'][0] == n\n"
      "assert list(h['NumPart_Total_HighWord']) == [0]*6\n"
      "assert list(h['MassTable']) == [0.0]*6\n"
      "assert h['NumFilesPerSnapshot'] == 1 and h['Redshift'] == 0.0 and h['Dimension'] == 2\n"
      "assert h['BoxSize'] == 4.0 and list(h['BoxSizeVector']) == [4.0, 2.0, 0.0]\n"
      "assert h['Flag_DoublePrecision'] == 1\n"
      "assert h['Case'].decode('utf-8') == open(sys.argv[3], encoding='utf-8').read()\n"
      "p = f['PartType0']\n"
      "for name in ['Coordinates', 'Velocities', 'MagneticField']:\n"
      "    assert p[name].shape == (n, 3) and p[name].dtype == np.float64, name\n"
      "for name in ['Masses', 'SmoothingLength', 'Density', 'Pressure', 'DivB', 'DivBError', 'InternalEnergy']:\n"
      "    assert p[name].shape == (n,) and p[name].dtype == np.float64, name\n"
      "assert p['ParticleIDs'].dtype == np.uint64 and p['ParticleIDs'][1] == 2**60 + 3\n"
      "assert p['Coordinates'][2, 1] == float(sys.argv[2])\n"
      "assert f['Restart/State'].shape == (6 * (2 + 6 + 1),)\n"
      "assert f['Header/SolverStats'].attrs['steps'] == 1234.0\n"
      "assert f['Header/RunInfo'].attrs['code'].decode() == 'spmode'\n"
      "print('h5py layout ok')\n";
  const std::string script_path = dir.file("check.py");
  std::ofstream(script_path) << script;
  std::ofstream(dir.file("case.txt"), std::ios::binary) << a.case_toml;
  const std::string cmd =
      py + " " + script_path + " " + path + " " + expected + " " + dir.file("case.txt") + " 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  REQUIRE(pipe != nullptr);
  std::string output;
  char buf[256];
  while (std::fgets(buf, sizeof buf, pipe)) output += buf;
  const int status = ::pclose(pipe);
  INFO("h5py said: " << output);
  CHECK(status == 0);
  CHECK(output.find("h5py layout ok") != std::string::npos);
}
