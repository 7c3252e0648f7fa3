// What a snapshot costs to write and to read back (checksums verified), for N particles
// in 3D with the restart state and derivative, as spmode run writes them:
//
//   build/bench_snapshot [N] [DIR]        (defaults: 1000000, the system's temp folder)
//
// Prints the file size and the fastest of 3 writes and of 3 reads (wall time: the disk
// and the page cache are part of the cost), one row each.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "spmode/io/snapshot.hpp"

using namespace spmode;

int main(int argc, char** argv) {
  const std::size_t n = argc > 1 ? std::stoul(argv[1]) : 1000000;
  const std::filesystem::path dir = argc > 2 ? argv[2] : std::filesystem::temp_directory_path().string();
  const std::string path = (dir / "spmode_bench_snapshot.h5").string();
  Snapshot s;
  s.time = 0.25;
  s.dim = 3;
  s.box_size = {4, 2, 2};
  s.box_min = {-2, -1, -1};
  const auto fill = [&](std::vector<double>& v, std::size_t count, double salt) {
    v.resize(count);
    for (std::size_t i = 0; i < count; ++i) v[i] = std::sin(0.37 * double(i) + salt);
  };
  fill(s.coordinates, 3 * n, 0.1);
  fill(s.velocities, 3 * n, 0.2);
  fill(s.masses, n, 0.3);
  fill(s.smoothing_length, n, 0.4);
  fill(s.density, n, 0.5);
  fill(s.magnetic_field, 3 * n, 0.6);
  fill(s.pressure, n, 0.7);
  fill(s.divb, n, 0.8);
  fill(s.divb_err, n, 0.9);
  s.ids.resize(n);
  for (std::size_t a = 0; a < n; ++a) s.ids[a] = a + 1;
  s.case_toml = "[scene]\ndim = 3\n";
  s.stats = {{"output_index", 1.0}};
  s.state_layout = {3, n, false};
  fill(s.solver_state, s.state_layout.size(), 1.0);
  fill(s.restart_derivative, s.state_layout.size(), 1.1);
  s.restart_time = 0.25;
  s.restart_dt = 1e-3;
  s.restart_courant_dt = 2e-3;

  using clock = std::chrono::steady_clock;
  double write_s = INFINITY, read_s = INFINITY;
  for (int k = 0; k < 3; ++k) {
    const auto t0 = clock::now();
    write_snapshot(path, s);
    const auto t1 = clock::now();
    const Snapshot back = read_snapshot(path);
    const auto t2 = clock::now();
    if (back.num_particles() != n) return std::fprintf(stderr, "bench_snapshot: read back wrong\n"), 1;
    write_s = std::min(write_s, std::chrono::duration<double>(t1 - t0).count());
    read_s = std::min(read_s, std::chrono::duration<double>(t2 - t1).count());
  }
  const double mb = double(std::filesystem::file_size(path)) / 1e6;
  std::printf("particles %zu  file %.1f MB  write %.3f s (%.0f MB/s)  read %.3f s (%.0f MB/s)\n", n, mb,
              write_s, mb / write_s, read_s, mb / read_s);
  std::filesystem::remove(path);
  return 0;
}
