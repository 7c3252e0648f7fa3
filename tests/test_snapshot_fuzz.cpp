// Fuzzing read_snapshot: a valid snapshot with restart data, damaged at random (flipped
// bits, bytes overwritten with random or extreme values, truncation, byte ranges duplicated
// or deleted), must be either read back exactly as written or refused with one line that
// names the file. Nothing else: no other exception, no crash or hang, no output from HDF5,
// no HDF5 id left open. Since every value in a snapshot is covered by a checksum (HDF5's on
// metadata and chunks, spmode's CRC-32 on data, restart scalars and the case text), a read
// that succeeds must give the original values: the mutation hit bytes that carry none
// (free space, padding, unused header room).
//
// Bounded by time: SPMODE_FUZZ_SECONDS (default 10). SPMODE_FUZZ_SEED changes the fixed
// seed; SPMODE_FUZZ_ITERATION replays one iteration only (each draws from its own generator
// seeded by the seed and its number); SPMODE_FUZZ_VERBOSE=1 prints every iteration. On a crash or a hang the damaged input is left on
// disk at the printed path, and HDF5's or a sanitizer's stderr in the file beside it.
#include <doctest/doctest.h>

#include <fcntl.h>
#include <hdf5.h>
#include <signal.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "spmode/io/snapshot.hpp"

using namespace spmode;
namespace fs = std::filesystem;

namespace {

using Bytes = std::vector<unsigned char>;

Bytes file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}
void put_bytes(const std::string& path, const Bytes& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(bytes.data()), static_cast<std::streamsize>(bytes.size()));
}

bool same_bits(const std::vector<double>& a, const std::vector<double>& b) {
  return a.size() == b.size() &&
         (a.empty() || std::memcmp(a.data(), b.data(), a.size() * sizeof(double)) == 0);
}
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// The first field in which b differs from a ("" if none): every field read_snapshot fills.
std::string first_difference(const Snapshot& a, const Snapshot& b) {
  if (!same_bits(a.time, b.time)) return "time";
  if (a.dim != b.dim) return "dim";
  for (int d = 0; d < 3; ++d) {
    if (!same_bits(a.box_size[d], b.box_size[d])) return "box_size";
    if (!same_bits(a.box_min[d], b.box_min[d])) return "box_min";
  }
  if (a.periodic != b.periodic) return "periodic";
  const std::pair<const std::vector<double>*, const std::vector<double>*> fields[] = {
      {&a.coordinates, &b.coordinates},     {&a.velocities, &b.velocities},
      {&a.masses, &b.masses},               {&a.smoothing_length, &b.smoothing_length},
      {&a.density, &b.density},             {&a.magnetic_field, &b.magnetic_field},
      {&a.pressure, &b.pressure},           {&a.divb, &b.divb},
      {&a.divb_err, &b.divb_err},           {&a.internal_energy, &b.internal_energy},
      {&a.solver_state, &b.solver_state},   {&a.restart_derivative, &b.restart_derivative},
      {&a.restart_previous_derivative, &b.restart_previous_derivative}};
  for (std::size_t i = 0; i < std::size(fields); ++i)
    if (!same_bits(*fields[i].first, *fields[i].second)) return "array #" + std::to_string(i);
  if (a.ids != b.ids) return "ids";
  if (a.case_toml != b.case_toml) return "case_toml";
  if (a.stats.size() != b.stats.size()) return "stats";
  for (const auto& [name, x] : a.stats)
    if (!b.stats.count(name) || !same_bits(x, b.stats.at(name))) return "stats " + name;
  if (a.string_attrs != b.string_attrs) return "string_attrs";
  if (a.state_layout.dim != b.state_layout.dim || a.state_layout.n != b.state_layout.n ||
      a.state_layout.has_energy != b.state_layout.has_energy)
    return "state_layout";
  if (!same_bits(a.restart_time, b.restart_time)) return "restart_time";
  if (!same_bits(a.restart_dt, b.restart_dt)) return "restart_dt";
  if (a.restart_step != b.restart_step) return "restart_step";
  if (!same_bits(a.restart_courant_dt, b.restart_courant_dt)) return "restart_courant_dt";
  if (!same_bits(a.restart_previous_dt, b.restart_previous_dt)) return "restart_previous_dt";
  return "";
}

// A small snapshot (so that metadata is a good share of the bytes) with every field,
// restart data with both derivatives, and zeros (the third coordinate in 2D) where
// Fletcher-32's blind spot lies.
Snapshot fuzz_snapshot(std::size_t n) {
  Snapshot s;
  s.time = 0.75;
  s.dim = 2;
  s.box_size = {1.0, 0.5, 0.0};
  s.box_min = {-0.5, -0.25, 0.0};
  s.periodic = {true, false, true};
  const auto fill = [&](std::vector<double>& v, std::size_t count, double salt) {
    v.resize(count);
    for (std::size_t i = 0; i < count; ++i) v[i] = std::sin(salt + 0.61 * static_cast<double>(i));
  };
  fill(s.coordinates, 3 * n, 0.1);
  for (std::size_t i = 0; i < n; ++i) s.coordinates[3 * i + 2] = 0.0;
  fill(s.velocities, 3 * n, 0.2);
  fill(s.masses, n, 0.3);
  fill(s.smoothing_length, n, 0.4);
  fill(s.density, n, 0.5);
  fill(s.magnetic_field, 3 * n, 0.6);
  fill(s.pressure, n, 0.7);
  fill(s.divb, n, 0.8);
  fill(s.divb_err, n, 0.9);
  fill(s.internal_energy, n, 1.0);
  for (std::size_t i = 0; i < n; ++i) s.ids.push_back(1000 + i);
  s.case_toml = "[scene]\ndim = 2\nparticles = 6\n[output]\nsnapshots = true\n";
  s.stats = {{"steps", 12.0}, {"output_index", 3.0}};
  s.string_attrs = {{"code", "spmode"}, {"integrator", "leapfrog"}};
  s.state_layout = StateLayout{2, n, true};
  fill(s.solver_state, s.state_layout.size(), 1.1);
  fill(s.restart_derivative, s.state_layout.size(), 1.2);
  fill(s.restart_previous_derivative, s.state_layout.size(), 1.3);
  s.restart_time = s.time;
  s.restart_dt = 1.0 / 64.0;
  s.restart_step = 48;
  s.restart_courant_dt = 0.02;
  s.restart_previous_dt = 0.015;
  return s;
}

std::uint64_t env_number(const char* name, std::uint64_t fallback) {
  const char* text = std::getenv(name);
  return text && *text ? std::strtoull(text, nullptr, 0) : fallback;
}

// Where the file's metadata structures begin: the signatures of the 1.8+ format's object
// headers, chunk indexes, B-trees and heaps (and the superblock). Half the mutations land
// within 128 bytes after one, so that large files are not damaged in their data only.
std::vector<std::size_t> hotspots(const Bytes& b) {
  std::vector<std::size_t> out{0};
  for (const char* sig : {"OHDR", "OCHK", "FAHD", "FADB", "EAHD", "EAIB", "EADB", "BTHD", "BTIN",
                          "BTLF", "FRHP", "FHDB", "FHIB", "FSHD", "FSSE", "SMTB", "HEAP", "TREE",
                          "SNOD", "GCOL"})
    for (std::size_t i = 0; i + 4 <= b.size(); ++i)
      if (std::memcmp(b.data() + i, sig, 4) == 0) out.push_back(i);
  return out;
}

// One random mutation of `b`; returns what it did, for the failure report.
std::string mutate(Bytes& b, const std::vector<std::size_t>& spots, std::mt19937_64& rng) {
  const auto below = [&](std::size_t k) { return k == 0 ? std::size_t{0} : static_cast<std::size_t>(rng() % k); };
  if (b.empty()) return "nothing (empty)";
  std::size_t at = below(b.size());
  if (rng() % 2 == 0 && !spots.empty()) at = std::min(b.size() - 1, spots[below(spots.size())] + below(128));
  switch (rng() % 7) {
    case 0: {
      const unsigned bit = static_cast<unsigned>(rng() % 8);
      b[at] ^= static_cast<unsigned char>(1u << bit);
      return "flip bit " + std::to_string(bit) + " at " + std::to_string(at);
    }
    case 1: {
      const std::size_t len = std::min(1 + below(16), b.size() - at);
      for (std::size_t i = 0; i < len; ++i) b[at + i] = static_cast<unsigned char>(rng());
      return "random bytes at " + std::to_string(at) + " +" + std::to_string(len);
    }
    case 2: {
      // Extreme little-endian numbers where sizes, counts and addresses live, aligned.
      static const std::uint64_t extremes[] = {
          0, ~std::uint64_t{0}, 0x7fffffff, 0x80000000, 2000000000, 0xffffffff,
          std::uint64_t{1} << 62, 1, 2, 3, 0x7fffffffffffffff};
      const std::uint64_t x = extremes[below(std::size(extremes))];
      const std::size_t width = std::size_t{1} << (rng() % 4);  // 1, 2, 4 or 8 bytes
      const std::size_t start = std::min(at - at % width, b.size() - std::min(width, b.size()));
      for (std::size_t i = 0; i < width && start + i < b.size(); ++i)
        b[start + i] = static_cast<unsigned char>(x >> (8 * i));
      return "extreme " + std::to_string(x) + " (" + std::to_string(width) + " bytes) at " +
             std::to_string(start);
    }
    case 3:
      b.resize(at);
      return "truncate at " + std::to_string(at);
    case 4: {
      const std::size_t len = std::min(1 + below(64), b.size() - at);
      const std::size_t to = below(b.size() + 1);
      const Bytes copy(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at + len));
      b.insert(b.begin() + static_cast<long>(to), copy.begin(), copy.end());
      return "duplicate " + std::to_string(at) + " +" + std::to_string(len) + " to " + std::to_string(to);
    }
    case 5: {
      const std::size_t len = std::min(1 + below(64), b.size() - at);
      b.erase(b.begin() + static_cast<long>(at), b.begin() + static_cast<long>(at + len));
      return "delete " + std::to_string(at) + " +" + std::to_string(len);
    }
    default: {
      // Fletcher-32's blind spot: an aligned 16-bit word 0x0000 made 0xffff.
      std::vector<std::size_t> zeros;
      for (std::size_t i = 0; i + 1 < b.size(); i += 2)
        if (b[i] == 0 && b[i + 1] == 0) zeros.push_back(i);
      if (zeros.empty()) return "no zero word";
      const std::size_t z = zeros[below(zeros.size())];
      b[z] = b[z + 1] = 0xff;
      return "zero word to 0xffff at " + std::to_string(z);
    }
  }
}

// The hang watchdog: SIGALRM prints a prepared line (to stdout: stderr is captured) and
// ends the process, leaving the input on disk.
char watchdog_line[512];
void on_alarm(int) {
  const ssize_t ignored = ::write(1, watchdog_line, std::strlen(watchdog_line));
  (void)ignored;
  ::_exit(3);
}

// Redirects stderr (fd 2) to a file while alive.
struct StderrToFile {
  int saved = -1;
  explicit StderrToFile(const std::string& path) {
    std::fflush(stderr);
    saved = ::dup(2);
    const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    ::dup2(fd, 2);
    ::close(fd);
  }
  ~StderrToFile() {
    std::fflush(stderr);
    ::dup2(saved, 2);
    ::close(saved);
  }
  StderrToFile(const StderrToFile&) = delete;
  StderrToFile& operator=(const StderrToFile&) = delete;
};

}  // namespace

TEST_CASE("snapshot fuzz: a damaged file is read exactly or refused with one line") {
  const std::uint64_t seed = env_number("SPMODE_FUZZ_SEED", 20240611);
  const double seconds = static_cast<double>(env_number("SPMODE_FUZZ_SECONDS", 10));
  const char* replay_text = std::getenv("SPMODE_FUZZ_ITERATION");
  const bool replay = replay_text && *replay_text;
  const std::uint64_t replay_iteration = env_number("SPMODE_FUZZ_ITERATION", 0);
  const bool verbose = env_number("SPMODE_FUZZ_VERBOSE", 0) != 0;  // a line per iteration

  const fs::path dir = fs::temp_directory_path() / ("spmode_fuzz_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  const std::string input = (dir / "input.h5").string(), errors = (dir / "stderr.txt").string();

  // Three originals: the full snapshot; one with no particles (contiguous, empty
  // datasets); and one with the required fields only, large enough (45000 particles, 3.2
  // MB) for datasets of two chunks, which HDF5 indexes with a fixed array.
  std::vector<Snapshot> originals{fuzz_snapshot(6), fuzz_snapshot(0), fuzz_snapshot(45000)};
  originals[1].solver_state.clear();
  for (auto* v : {&originals[2].smoothing_length, &originals[2].density,
                  &originals[2].magnetic_field, &originals[2].pressure, &originals[2].divb,
                  &originals[2].divb_err, &originals[2].internal_energy, &originals[2].solver_state,
                  &originals[2].restart_derivative, &originals[2].restart_previous_derivative})
    v->clear();
  std::vector<Bytes> bases;
  std::vector<std::vector<std::size_t>> spots;
  for (std::size_t k = 0; k < originals.size(); ++k) {
    const std::string path = (dir / ("base" + std::to_string(k) + ".h5")).string();
    write_snapshot(path, originals[k]);
    originals[k] = read_snapshot(path);  // as read back (the unwritten restart fields zero)
    bases.push_back(file_bytes(path));
    spots.push_back(hotspots(bases.back()));
  }
  std::printf("snapshot fuzz: seed %llu, %.0f s (SPMODE_FUZZ_SEED, SPMODE_FUZZ_SECONDS); "
              "on a crash the input is left at %s, stderr in %s\n",
              static_cast<unsigned long long>(seed), seconds, input.c_str(), errors.c_str());
  std::fflush(stdout);

  struct sigaction action {};
  action.sa_handler = on_alarm;
  struct sigaction previous {};
  sigaction(SIGALRM, &action, &previous);

  std::map<std::string, long> outcomes;
  long iterations = 0, failures = 0;
  const auto start = std::chrono::steady_clock::now();
  {
    StderrToFile quiet(errors);
    for (std::uint64_t i = replay ? replay_iteration : 0;; ++i) {
      if (replay ? i != replay_iteration
                 : std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() >= seconds)
        break;
      std::mt19937_64 rng(seed ^ (0x9e3779b97f4a7c15ull * (i + 1)));
      const std::uint64_t pick = rng() % 16;  // the small file mostly: fast, metadata-rich
      const std::size_t k = pick < 12 ? 0 : pick < 14 ? 1 : 2;
      Bytes b = bases[k];
      std::string what;
      for (int m = 0, count = 1 + static_cast<int>(rng() % 3); m < count; ++m)
        what += (m ? "; " : "") + mutate(b, spots[k], rng);
      put_bytes(input, b);
      std::snprintf(watchdog_line, sizeof watchdog_line,
                    "snapshot fuzz: read_snapshot still running after 30 s: seed %llu iteration %llu "
                    "(%s); input left at %s\n",
                    static_cast<unsigned long long>(seed), static_cast<unsigned long long>(i),
                    what.c_str(), input.c_str());
      ::alarm(30);
      std::string outcome, problem;
      try {
        const Snapshot got = read_snapshot(input);
        const std::string diff = first_difference(originals[k], got);
        outcome = diff.empty() ? "read back exactly" : "read back with different values";
        if (!diff.empty()) problem = "read back with a different " + diff;
      } catch (const std::runtime_error& e) {
        const std::string message = e.what();
        if (message.rfind("snapshot " + input + ": ", 0) != 0) problem = "the message does not name the file";
        if (message.find('\n') != std::string::npos) problem = "the message has several lines";
        if (message.size() > 1024) problem = "the message is over 1 KB";
        // Outcomes by kind of refusal (the message less the path and numbers).
        outcome = message.substr(std::min(message.size(), input.size() + 11));
        for (const char* kind : {"metadata checksum mismatch", "checksum mismatch", "truncated",
                                 "not an HDF5 file", "is missing", "shape", "stores"})
          if (outcome.find(kind) != std::string::npos) {
            outcome = kind;
            break;
          }
        if (outcome.size() > 60) outcome = outcome.substr(0, 60);
        if (!problem.empty()) problem += ": " + message;
      } catch (const std::exception& e) {
        problem = std::string("threw something other than std::runtime_error: ") + e.what();
      } catch (...) {
        problem = "threw something that is not a std::exception";
      }
      ::alarm(0);
      if (H5Fget_obj_count(H5F_OBJ_ALL, H5F_OBJ_ALL) != 0) problem = "HDF5 ids left open";
      ++iterations;
      ++outcomes[outcome];
      if (verbose)
        std::printf("%llu: %s -> %s\n", static_cast<unsigned long long>(i), what.c_str(), outcome.c_str());
      if (!problem.empty()) {
        ++failures;
        const std::string kept = (fs::temp_directory_path() /
                                  ("spmode_fuzz_failure_" + std::to_string(seed) + "_" +
                                   std::to_string(i) + ".h5")).string();
        if (failures <= 5) put_bytes(kept, b);
        FAIL_CHECK("seed " << seed << " iteration " << i << " (" << what << "): " << problem
                           << (failures <= 5 ? "; input kept at " + kept : std::string()));
      }
    }
  }
  sigaction(SIGALRM, &previous, nullptr);
  const double elapsed =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  std::printf("snapshot fuzz: %ld iterations in %.1f s, %ld failures; outcomes:\n", iterations,
              elapsed, failures);
  for (const auto& [outcome, count] : outcomes) std::printf("  %7ld  %s\n", count, outcome.c_str());
  std::fflush(stdout);

  // HDF5 printed nothing, ever.
  std::ifstream err(errors);
  const std::string stderr_text{std::istreambuf_iterator<char>(err), std::istreambuf_iterator<char>()};
  CHECK_MESSAGE(stderr_text.empty(), "stderr during the reads: " << stderr_text.substr(0, 2000));
  // The fuzzer did its job: it ran, and the checks it relies on fired (with the default
  // seed, thousands of iterations see each kind many times; a handful is a loose bound).
  if (!replay) {
    CHECK(iterations >= 100);
    if (iterations >= 1000) {
      CHECK(outcomes["checksum mismatch"] >= 5);
      CHECK(outcomes["metadata checksum mismatch"] >= 5);
      CHECK(outcomes["truncated"] >= 5);
      CHECK(outcomes["read back exactly"] >= 5);
    }
  }
  if (failures == 0) fs::remove_all(dir);
}
