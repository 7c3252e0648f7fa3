// Box (wrap, minimum image) and NeighbourList (cell list and k-d tree, periodic images,
// skin rule). Every comparison with brute force runs for both searches.
//
// Neighbour sets are compared for exact equality: the searches and the brute force share the
// pair criterion bit for bit, so no tolerance is involved. An independent image search
// written here (no Box::min_image) and lattice counts from integer enumeration guard
// against a wrong wrap that both the tree and the brute force might share.
#include <doctest/doctest.h>
#include <omp.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdlib>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

#include "neighbours/simd/binning_avx512.hpp"
#include "neighbours/build_arena.hpp"
#include "neighbours/simd/neighbour_rows_avx512.hpp"
#include "neighbours/row_blocks.hpp"
#include "neighbours/search_choice.hpp"
#include "neighbours/simd/sort_list_avx512.hpp"
#include "spmode/core/box.hpp"
#include "spmode/neighbours/neighbours.hpp"

using namespace spmode;

namespace {

constexpr double kSupport = 2.0;  // M4 cubic spline q_max
constexpr NeighbourSearch kSearches[2] = {NeighbourSearch::cells, NeighbourSearch::kd_tree};
constexpr ListOrder kOrders[2] = {ListOrder::ascending, ListOrder::as_found};

// lo = -0.3 (not 0, to exercise lo), different lengths per dimension.
template <int D>
Box<D> make_box(std::array<bool, D> periodic) {
  const double lengths[3] = {1.0, 1.3, 0.8};
  Box<D> box;
  for (int d = 0; d < D; ++d) {
    box.lo[d] = -0.3;
    box.hi[d] = -0.3 + lengths[d];
  }
  box.periodic = periodic;
  return box;
}

// h0 giving about `target` neighbours at number density n / V within support * h0.
template <int D>
double h_for_neighbours(double n, double volume, double target) {
  const double density = n / volume;
  if (D == 1) return target / (2.0 * density) / kSupport;
  if (D == 2) return std::sqrt(target / (M_PI * density)) / kSupport;
  return std::cbrt(3.0 * target / (4.0 * M_PI * density)) / kSupport;
}

struct Particles {
  std::vector<double> x, h;
};

// Random particles with h in [0.5, 1.5] h0, plus particles exactly on faces and corners,
// and a quarter of all particles moved out of the box: by whole box lengths in periodic
// dimensions (unwrapped positions), by a little in open ones.
template <int D>
Particles awkward_particles(const Box<D>& box, std::size_t n_random, double h0, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  Particles p;
  auto add = [&](const std::array<double, D>& pos) {
    for (int d = 0; d < D; ++d) p.x.push_back(pos[d]);
    p.h.push_back(h0 * (0.5 + unit(rng)));
  };
  for (std::size_t i = 0; i < n_random; ++i) {
    std::array<double, D> pos;
    for (int d = 0; d < D; ++d) pos[d] = box.lo[d] + box.length(d) * unit(rng);
    add(pos);
  }
  // Corners: every lo/hi combination.
  for (int mask = 0; mask < (1 << D); ++mask) {
    std::array<double, D> pos;
    for (int d = 0; d < D; ++d) pos[d] = (mask >> d) & 1 ? box.hi[d] : box.lo[d];
    add(pos);
  }
  // Faces: one coordinate on lo or hi, the others random.
  for (int d = 0; d < D; ++d)
    for (int side = 0; side < 2; ++side)
      for (int k = 0; k < 3; ++k) {
        std::array<double, D> pos;
        for (int e = 0; e < D; ++e) pos[e] = box.lo[e] + box.length(e) * unit(rng);
        pos[d] = side ? box.hi[d] : box.lo[d];
        add(pos);
      }
  // Out of the box.
  const std::size_t n = p.h.size();
  std::uniform_int_distribution<int> images(-3, 3);
  for (std::size_t a = 0; a < n; a += 4)
    for (int d = 0; d < D; ++d) {
      if (box.periodic[d])
        p.x[a * D + d] += images(rng) * box.length(d);
      else
        p.x[a * D + d] += (unit(rng) - 0.5) * 0.2 * box.length(d);
    }
  return p;
}

// Independent neighbour search: per dimension the nearest of the images x_b + k L
// (|k| <= 10), no Box::min_image, no wrap.
template <int D>
std::vector<std::vector<std::uint32_t>> reference_neighbours(const Box<D>& box, const Particles& p,
                                                             double support, double skin) {
  const std::size_t n = p.h.size();
  std::vector<std::vector<std::uint32_t>> lists(n);
  for (std::size_t a = 0; a < n; ++a)
    for (std::size_t b = 0; b < n; ++b) {
      if (a == b) continue;
      double r2 = 0.0;
      for (int d = 0; d < D; ++d) {
        const double dx = p.x[a * D + d] - p.x[b * D + d];
        double best = std::abs(dx);
        if (box.periodic[d])
          for (int k = -10; k <= 10; ++k) best = std::min(best, std::abs(dx + k * box.length(d)));
        r2 += best * best;
      }
      const double range = support * std::max(p.h[a], p.h[b]) + skin;
      if (r2 < range * range) lists[a].push_back(static_cast<std::uint32_t>(b));
    }
  return lists;
}

// The lists equal `expected` (sorted lists); as_found lists as sets (sorted here first).
template <int D>
void check_csr_matches(const NeighbourList<D>& list,
                       const std::vector<std::vector<std::uint32_t>>& expected) {
  REQUIRE(list.size() == expected.size());
  std::size_t total = 0;
  for (std::size_t a = 0; a < expected.size(); ++a) {
    const auto got = list.of(a);
    std::vector<std::uint32_t> got_v(got.begin(), got.end());
    if (list.order() == ListOrder::as_found) std::sort(got_v.begin(), got_v.end());
    if (got_v != expected[a]) {
      INFO("particle ", a, ": tree has ", got_v.size(), " neighbours, expected ",
           expected[a].size());
      CHECK(got_v == expected[a]);
      return;
    }
    total += expected[a].size();
  }
  CHECK(list.total_pairs() == total);
}

template <int D>
std::size_t count_pairs(const std::vector<std::vector<std::uint32_t>>& lists) {
  std::size_t total = 0;
  for (const auto& l : lists) total += l.size();
  return total;
}

template <int D>
void check_random_against_brute_force(std::array<bool, D> periodic, unsigned seed) {
  const Box<D> box = make_box<D>(periodic);
  const std::size_t n_random = D == 1 ? 150 : (D == 2 ? 300 : 400);
  const double h0 = h_for_neighbours<D>(n_random, box.volume(), 20.0);
  Particles p = awkward_particles<D>(box, n_random, h0, seed);
  // Each h its own, and one h for all (the AVX-512 search's uniform variant, which lists
  // the particle itself and drops it afterwards).
  for (const bool uniform_h : {false, true})
  for (double skin : {0.0, 0.2 * h0}) {
    CAPTURE(uniform_h);
    CAPTURE(skin);
    if (uniform_h) p.h.assign(p.h.size(), h0);
    const auto brute = brute_force_neighbours<D>(box, p.x, p.h, kSupport, skin);
    const auto reference = reference_neighbours<D>(box, p, kSupport, skin);
    CHECK(brute == reference);
    for (NeighbourSearch search : kSearches)
      for (ListOrder order : kOrders) {
        CAPTURE(static_cast<int>(search));
        CAPTURE(static_cast<int>(order));
        NeighbourList<D> list(box, kSupport, skin);
        set_search(list, search);
        list.set_order(order);
        list.build(p.x, p.h);
        CHECK(last_search(list) == search);
        check_csr_matches(list, brute);
      }
    // A real test: the face/corner particles must have periodic neighbours to find.
    CHECK(count_pairs<D>(brute) > 10 * p.h.size());
  }
}

// Number of integer vectors v != 0 with |v|^2 < r2 (the lattice neighbour count).
template <int D>
std::size_t lattice_count(double r2) {
  const int m = static_cast<int>(std::sqrt(r2)) + 1;
  std::size_t count = 0;
  int v[3] = {0, 0, 0};
  const int span = 2 * m + 1;
  int total = 1;
  for (int d = 0; d < D; ++d) total *= span;
  for (int i = 0; i < total; ++i) {
    int rest = i, s2 = 0;
    for (int d = 0; d < D; ++d) {
      v[d] = rest % span - m;
      rest /= span;
      s2 += v[d] * v[d];
    }
    if (s2 > 0 && s2 < r2) ++count;
  }
  return count;
}

// Cubic lattice of spacing dx filling a periodic box [0, m dx)^D (particles on the lo
// faces), every other particle moved by a whole box length (unwrapped).
template <int D>
Particles lattice(int m, double dx, double h) {
  Particles p;
  int total = 1;
  for (int d = 0; d < D; ++d) total *= m;
  for (int i = 0; i < total; ++i) {
    int rest = i;
    for (int d = 0; d < D; ++d) {
      double xd = (rest % m) * dx;
      rest /= m;
      if (i % 2 == 1) xd += (d % 2 == 0 ? 1.0 : -2.0) * m * dx;
      p.x.push_back(xd);
    }
    p.h.push_back(h);
  }
  return p;
}

template <int D>
Box<D> cube(double length, bool periodic) {
  Box<D> box;
  for (int d = 0; d < D; ++d) {
    box.lo[d] = 0.0;
    box.hi[d] = length;
    box.periodic[d] = periodic;
  }
  return box;
}

template <int D>
void check_lattice(int m) {
  // dx = 1/8: positions, images and distances are exact binary numbers.
  const double dx = 0.125;
  const Box<D> box = cube<D>(m * dx, true);
  // h = 1.2 dx: range 2.4 dx, no lattice distance sqrt(k) dx is near it.
  // h = 1.0 dx: range exactly 2 dx, the strict < must exclude the pairs at exactly 2 dx.
  for (double hfact : {1.2, 1.0}) {
    CAPTURE(hfact);
    const Particles p = lattice<D>(m, dx, hfact * dx);
    for (NeighbourSearch search : kSearches) {
      CAPTURE(static_cast<int>(search));
      NeighbourList<D> list(box, kSupport, 0.0);
      set_search(list, search);
      list.build(p.x, p.h);
      const std::size_t expected = lattice_count<D>(std::pow(kSupport * hfact, 2));
      for (std::size_t a = 0; a < list.size(); ++a) REQUIRE(list.of(a).size() == expected);
      check_csr_matches(list, brute_force_neighbours<D>(box, p.x, p.h, kSupport, 0.0));
    }
  }
  // Open box: the interior keeps the full count, the faces lose their periodic partners.
  const Box<D> open = cube<D>(m * dx, false);
  Particles p = lattice<D>(m, dx, 1.2 * dx);
  for (std::size_t i = 0; i < p.x.size(); ++i) p.x[i] = std::fmod(p.x[i] + 4 * m * dx, m * dx);
  for (NeighbourSearch search : kSearches) {
    CAPTURE(static_cast<int>(search));
    NeighbourList<D> list(open, kSupport, 0.0);
    set_search(list, search);
    list.build(p.x, p.h);
    check_csr_matches(list, brute_force_neighbours<D>(open, p.x, p.h, kSupport, 0.0));
    CHECK(list.of(0).size() < lattice_count<D>(std::pow(kSupport * 1.2, 2)));  // corner particle
  }
}

}  // namespace

TEST_CASE("Box: length, volume, wrap into [lo, hi)") {
  Box<3> box = make_box<3>({true, true, false});
  CHECK(box.length(1) == doctest::Approx(1.3).epsilon(1e-15));
  CHECK(box.volume() == doctest::Approx(1.0 * 1.3 * 0.8).epsilon(1e-14));
  const double L = box.length(0);
  CHECK(box.wrap(box.lo[0], 0) == box.lo[0]);
  CHECK(box.wrap(box.hi[0], 0) == box.lo[0]);  // hi is the image of lo
  const double below = std::nextafter(box.lo[0], -1.0);
  CHECK(box.wrap(below, 0) >= box.lo[0]);
  CHECK(box.wrap(below, 0) < box.hi[0]);
  const double below_hi = std::nextafter(box.hi[0], -1.0);
  CHECK(box.wrap(below_hi, 0) == below_hi);
  // 1e-12: a few round-offs of 7 L.
  CHECK(box.wrap(0.4 + 5 * L, 0) == doctest::Approx(0.4).epsilon(1e-12));
  CHECK(box.wrap(0.4 - 7 * L, 0) == doctest::Approx(0.4).epsilon(1e-12));
  CHECK(box.wrap(-0.25 - 3 * box.length(1), 1) == doctest::Approx(-0.25).epsilon(1e-12));
  CHECK(box.wrap(5.0, 2) == 5.0);  // open: identity
  std::mt19937_64 rng(1);
  std::uniform_real_distribution<double> wide(-20.0, 20.0);
  for (int i = 0; i < 1000; ++i) {
    const double x = wide(rng);
    const double w = box.wrap(x, 1);
    REQUIRE(w >= box.lo[1]);
    REQUIRE(w < box.hi[1]);
    const double k = (x - w) / box.length(1);
    CHECK(std::abs(k - std::round(k)) < 1e-12);  // w differs from x by whole lengths
  }
}

TEST_CASE("Box: minimum image") {
  Box<3> box = make_box<3>({true, false, true});
  const double L0 = box.length(0), L2 = box.length(2);
  double dx[3] = {0.9 * L0, 0.9, -0.6 * L2};
  box.min_image(dx);
  CHECK(dx[0] == doctest::Approx(-0.1 * L0).epsilon(1e-14));
  CHECK(dx[1] == 0.9);  // open: unchanged
  CHECK(dx[2] == doctest::Approx(0.4 * L2).epsilon(1e-14));
  double far[3] = {3.2 * L0, -7.0, -4.3 * L2};
  box.min_image(far);
  CHECK(far[0] == doctest::Approx(0.2 * L0).epsilon(1e-12));
  CHECK(far[1] == -7.0);
  CHECK(far[2] == doctest::Approx(-0.3 * L2).epsilon(1e-12));
  std::mt19937_64 rng(2);
  std::uniform_real_distribution<double> wide(-10.0, 10.0);
  for (int i = 0; i < 1000; ++i) {
    double d[3] = {wide(rng), wide(rng), wide(rng)};
    const double orig = d[2];
    box.min_image(d);
    REQUIRE(std::abs(d[2]) <= 0.5 * L2 * (1 + 1e-15));
    const double k = (orig - d[2]) / L2;
    CHECK(std::abs(k - std::round(k)) < 1e-12);
  }
}

TEST_CASE("Box: validate rejects an empty dimension") {
  Box<2> box = make_box<2>({true, true});
  box.hi[1] = box.lo[1];
  CHECK_THROWS_AS(box.validate(), std::invalid_argument);
  CHECK_THROWS_AS(NeighbourList<2>(box, kSupport, 0.0), std::invalid_argument);
}

TEST_CASE("NeighbourList equals brute force: random particles, faces, corners, unwrapped") {
  SUBCASE("1D") {
    check_random_against_brute_force<1>({true}, 11);
    check_random_against_brute_force<1>({false}, 12);
  }
  SUBCASE("2D") {
    check_random_against_brute_force<2>({true, true}, 21);
    check_random_against_brute_force<2>({false, false}, 22);
    check_random_against_brute_force<2>({true, false}, 23);
    check_random_against_brute_force<2>({false, true}, 24);
  }
  SUBCASE("3D") {
    check_random_against_brute_force<3>({true, true, true}, 31);
    check_random_against_brute_force<3>({false, false, false}, 32);
    check_random_against_brute_force<3>({true, false, true}, 33);
    check_random_against_brute_force<3>({false, true, false}, 34);
  }
}

// 3D awkward particles in `box` (periodic x and z), each h its own and one h for all, skin
// 0.1 h0: both searches must give brute force's lists.
void check_box_against_brute_force(const Box<3>& box, unsigned seed) {
  const double h0 = h_for_neighbours<3>(400, box.volume(), 20.0);
  Particles p = awkward_particles<3>(box, 400, h0, seed);
  for (const bool uniform_h : {false, true}) {
    CAPTURE(uniform_h);
    if (uniform_h) p.h.assign(p.h.size(), h0);
    const auto brute = brute_force_neighbours<3>(box, p.x, p.h, kSupport, 0.1 * h0);
    CHECK(count_pairs<3>(brute) > 10 * p.h.size());
    for (NeighbourSearch search : kSearches)
      for (ListOrder order : kOrders) {
        CAPTURE(static_cast<int>(search));
        CAPTURE(static_cast<int>(order));
        NeighbourList<3> list(box, kSupport, 0.1 * h0);
        set_search(list, search);
        list.set_order(order);
        list.build(p.x, p.h);
        check_csr_matches(list, brute);
      }
  }
}

TEST_CASE("NeighbourList equals brute force far from the origin (double-precision search)") {
  // A box at 2e4 with ranges ~0.1: coordinates 2e5 ranges large, where float rounding
  // (~1e-3 of a range) is too coarse for the single-precision AVX-512 search, so the
  // double one runs (cell_lists.cpp, single_band); the portable loop under
  // SPMODE_PORTABLE_SIMD=1. Both must still give brute force's lists, variable and uniform h.
  Box<3> box = make_box<3>({true, false, true});
  for (int d = 0; d < 3; ++d) {
    box.lo[d] += 2e4;
    box.hi[d] += 2e4;
  }
  check_box_against_brute_force(box, 35);
}

TEST_CASE("NeighbourList equals brute force at tiny and huge length scales") {
  // Box and particles scaled by 1e-22 and 1e21: the squares of the distances, fine in
  // double, would underflow or overflow in float, so the float search must not run there.
  for (const double scale : {1e-22, 1e21}) {
    CAPTURE(scale);
    Box<3> box = make_box<3>({true, false, true});
    for (int d = 0; d < 3; ++d) {
      box.lo[d] *= scale;
      box.hi[d] *= scale;
    }
    check_box_against_brute_force(box, 36);
  }
}

TEST_CASE("NeighbourList on a lattice far from the origin: the float search near its limit") {
  // dx = 0.1 at an origin of 600: coordinates ~3000 ranges large put the float search's
  // rounding band at ~0.6 % of the range, below its 1 % limit (cell_lists.cpp,
  // single_band), so it runs, periodic ghosts included. In float, 600 + k dx is off by up
  // to ~3e-5 (a few 1e-4 of the range); at h = 1.0 dx the lattice pairs at 2 dx, the range
  // itself, are then decided by the band's exact test (without the band the float search
  // gets them wrong: the test fails with single_band = 0). At h = 1.2 dx no pair is near
  // the range and the counts are the lattice's.
  const double dx = 0.1, origin = 600.0;
  const int m = 9;
  Box<3> box = cube<3>(m * dx, true);
  for (int d = 0; d < 3; ++d) {
    box.lo[d] += origin;
    box.hi[d] += origin;
  }
  for (double hfact : {1.2, 1.0}) {
    CAPTURE(hfact);
    Particles p = lattice<3>(m, dx, hfact * dx);
    for (double& xi : p.x) xi += origin;
    for (const bool uniform_h : {true, false}) {
      CAPTURE(uniform_h);
      if (!uniform_h)
        for (std::size_t a = 0; a < p.h.size(); a += 3) p.h[a] = 0.9 * hfact * dx;
      NeighbourList<3> list(box, kSupport, 0.0);
      set_search(list, NeighbourSearch::cells);
      list.build(p.x, p.h);
      if (uniform_h && hfact == 1.2) {
        const std::size_t expected = lattice_count<3>(std::pow(kSupport * hfact, 2));
        for (std::size_t a = 0; a < list.size(); ++a) REQUIRE(list.of(a).size() == expected);
      }
      check_csr_matches(list, brute_force_neighbours<3>(box, p.x, p.h, kSupport, 0.0));
    }
  }
}

TEST_CASE("NeighbourList on lattices: exact counts from integer enumeration") {
  SUBCASE("1D") { check_lattice<1>(40); }
  SUBCASE("2D") { check_lattice<2>(16); }
  SUBCASE("3D") { check_lattice<3>(9); }
}

TEST_CASE("NeighbourList: a periodic pair across the faces, and the same pair in an open box") {
  // Two particles 0.1 apart through the x faces, 0.8 apart inside the box.
  const std::vector<double> x = {0.05, 0.5, 0.95 + 3.0, 0.5};  // second one unwrapped by 3 L
  const std::vector<double> h = {0.06, 0.06};                    // range 0.12
  NeighbourList<2> periodic(cube<2>(1.0, true), kSupport, 0.0);
  periodic.build(x, h);
  REQUIRE(periodic.of(0).size() == 1);
  CHECK(periodic.of(0)[0] == 1);
  CHECK(periodic.of(1)[0] == 0);
  NeighbourList<2> open(cube<2>(1.0, false), kSupport, 0.0);
  std::vector<double> x_open = {0.05, 0.5, 0.95, 0.5};
  open.build(x_open, h);
  CHECK(open.of(0).empty());
}

TEST_CASE("NeighbourList: identical lists for any thread count") {
  const Box<3> box = make_box<3>({true, true, true});
  const double h0 = h_for_neighbours<3>(2000, box.volume(), 30.0);
  const Particles p = awkward_particles<3>(box, 2000, h0, 7);
  const int saved = omp_get_max_threads();
  // Both searches and both orders, each with every thread count, must give the same lists
  // entry for entry, as_found ones too (the first ones, themselves checked against brute
  // force).
  for (NeighbourSearch search : kSearches)
    for (ListOrder order : kOrders) {
      std::vector<std::vector<std::uint32_t>> lists;
      for (int threads : {1, 2, 3, 5}) {
        CAPTURE(static_cast<int>(search));
        CAPTURE(static_cast<int>(order));
        CAPTURE(threads);
        omp_set_num_threads(threads);
        NeighbourList<3> list(box, kSupport, 0.1 * h0);
        set_search(list, search);
        list.set_order(order);
        list.build(p.x, p.h);
        std::vector<std::vector<std::uint32_t>> got(list.size());
        for (std::size_t a = 0; a < list.size(); ++a) got[a].assign(list.of(a).begin(), list.of(a).end());
        if (lists.empty()) {
          lists = got;
          CHECK(list.total_pairs() > 20 * p.h.size());
          check_csr_matches(list, brute_force_neighbours<3>(box, p.x, p.h, kSupport, 0.1 * h0));
        } else {
          CHECK(got == lists);
        }
      }
    }
  omp_set_num_threads(saved);
}

// The search's row scheduler alone: random layouts of rows (empty ones among them), 1 to 6
// planned blocks, teams of 1 up to the planned size, all taking at once: every row is taken
// exactly once. A single thread takes its own block front to back, then each other block
// back to front, and the blocks split the particles as planned.
TEST_CASE("RowBlocks: every row taken exactly once, by any team up to the planned size") {
  std::mt19937 rng(23);
  for (int trial = 0; trial < 300; ++trial) {
    const int blocks = 1 + trial % 6;
    const std::size_t n_rows = 1 + rng() % 200;
    std::vector<std::size_t> first(n_rows + 1, 0);  // particles before row r
    for (std::size_t r = 0; r < n_rows; ++r) first[r + 1] = first[r] + (rng() % 4 == 0 ? 0 : rng() % 50);
    const std::size_t n = first[n_rows];
    detail::RowBlocks rows;
    rows.plan(blocks, n_rows, n, [&](std::size_t r) { return first[r]; });
    // One thread: the order is fixed. Each block from the first row whose particles start
    // at or after n u / blocks.
    std::vector<std::size_t> bound(blocks + 1, n_rows);
    bound[0] = 0;
    for (int u = 1; u < blocks; ++u) {
      bound[u] = bound[u - 1];
      while (bound[u] < n_rows && first[bound[u]] < n * std::size_t(u) / std::size_t(blocks)) ++bound[u];
    }
    const int t0 = static_cast<int>(rng() % blocks);
    std::vector<std::size_t> expected, got;
    for (std::size_t r = bound[t0]; r < bound[t0 + 1]; ++r) expected.push_back(r);
    for (int k = 1; k < blocks; ++k) {
      const int u = (t0 + k) % blocks;
      for (std::size_t r = bound[u + 1]; r > bound[u]; --r) expected.push_back(r - 1);
    }
    for (std::size_t r; rows.take(t0, r);) got.push_back(r);
    CAPTURE(trial);
    CHECK(got == expected);
    // Teams at once: a count per row.
    const int team = 1 + static_cast<int>(rng() % blocks);
    rows.plan(blocks, n_rows, n, [&](std::size_t r) { return first[r]; });
    std::vector<std::atomic<int>> taken(n_rows);
#pragma omp parallel num_threads(team)
    {
      const int t = omp_get_thread_num();
      for (std::size_t r; rows.take(t, r);) taken[r].fetch_add(1, std::memory_order_relaxed);
    }
    int wrong = 0;
    for (auto& c : taken) wrong += c.load() != 1;
    CHECK(wrong == 0);
  }
}

// A team smaller than the thread count the build plans for: inside an outer parallel
// region (nesting off) each thread's build plans blocks of rows for 3 threads and gets a
// team of 1, which then takes every other block from its back. Its lists must be the
// 1-thread build's, entry for entry.
TEST_CASE("NeighbourList: identical lists from a team smaller than the planned one") {
  const Box<3> box = make_box<3>({true, true, false});
  const double h0 = h_for_neighbours<3>(3000, box.volume(), 30.0);
  const Particles p = awkward_particles<3>(box, 3000, h0, 5);
  const int saved = omp_get_max_threads(), saved_levels = omp_get_max_active_levels();
  for (ListOrder order : kOrders) {
    CAPTURE(static_cast<int>(order));
    omp_set_num_threads(1);
    NeighbourList<3> reference(box, kSupport, 0.1 * h0);
    set_search(reference, NeighbourSearch::cells);
    reference.set_order(order);
    reference.build(p.x, p.h);
    omp_set_num_threads(3);
    omp_set_max_active_levels(1);
    std::vector<std::vector<std::vector<std::uint32_t>>> got(2);
    std::vector<int> planned(2, 0), team(2, 0);
#pragma omp parallel num_threads(2)
    {
      const int t = omp_get_thread_num();
      planned[t] = omp_get_max_threads();
#pragma omp parallel
      team[t] = omp_get_num_threads();
      NeighbourList<3> list(box, kSupport, 0.1 * h0);
      set_search(list, NeighbourSearch::cells);
      list.set_order(order);
      list.build(p.x, p.h);
      for (std::size_t a = 0; a < list.size(); ++a) got[t].emplace_back(list.of(a).begin(), list.of(a).end());
    }
    omp_set_max_active_levels(saved_levels);
    omp_set_num_threads(saved);
    for (int t = 0; t < 2; ++t) {
      CAPTURE(t);
      CHECK(planned[t] == 3);  // (else this test would not test the stealing)
      CHECK(team[t] == 1);
      REQUIRE(got[t].size() == reference.size());
      for (std::size_t a = 0; a < reference.size(); ++a)
        CHECK(std::equal(got[t][a].begin(), got[t][a].end(), reference.of(a).begin(), reference.of(a).end()));
    }
  }
}

// Above 65 536 particles (kParallelBinningMin in src/neighbours/build_stages.hpp) the binning's loops
// run in parallel too: the cell lists of 1 and 2 threads, periodic and open, equal the k-d
// tree's (the k-d tree is checked against brute force above; brute force is too slow here).
TEST_CASE("NeighbourList: identical lists for any thread count where the binning is parallel") {
  const int saved = omp_get_max_threads();
  for (bool periodic : {true, false}) {
    CAPTURE(periodic);
    const Box<3> box = make_box<3>({periodic, periodic, periodic});
    const std::size_t n = 70000;
    const double h0 = h_for_neighbours<3>(n, box.volume(), 12.0);
    const Particles p = awkward_particles<3>(box, n, h0, 11);
    NeighbourList<3> tree(box, kSupport, 0.1 * h0);
    set_search(tree, NeighbourSearch::kd_tree);
    tree.build(p.x, p.h);
    std::vector<std::vector<std::uint32_t>> expected(tree.size());
    for (std::size_t a = 0; a < tree.size(); ++a) expected[a].assign(tree.of(a).begin(), tree.of(a).end());
    CHECK(tree.total_pairs() > 8 * p.h.size());
    for (int threads : {1, 2})
      for (ListOrder order : kOrders) {
        CAPTURE(threads);
        CAPTURE(static_cast<int>(order));
        omp_set_num_threads(threads);
        NeighbourList<3> list(box, kSupport, 0.1 * h0);
        set_search(list, NeighbourSearch::cells);
        list.set_order(order);
        list.build(p.x, p.h);
        check_csr_matches(list, expected);
        list.build(p.x, p.h);  // again: into the slots of the first build
        check_csr_matches(list, expected);
      }
  }
  omp_set_num_threads(saved);
}

#if SPMODE_HAVE_AVX512_PATH
// The AVX-512 list sort against std::sort: every length from 0 to 300 (the networks up to
// 256, std::sort beyond), values from narrow ranges (many repeats), ranges just inside and
// just outside the 16-bit lanes' span (2^16 - 1 values: 16-bit; 2^16: 32-bit), offset from
// 0 or from near 2^32, and wide ones; the dropped value present once, several times or not
// at all, and also outside the others' span; nothing stored past the end.
TEST_CASE("sort_list_avx512 equals std::sort without the dropped entries") {
  if (!__builtin_cpu_supports("x86-64-v4")) return;  // (the kernel needs the CPU)
  std::mt19937 rng(5);
  const std::uint32_t spans[] = {40, 0xFFFF, 0x10000, 100000, 0xFFFFFFFEu};
  for (std::size_t m = 0; m <= 300; ++m)
    for (int trial = 0; trial < 20; ++trial) {
      CAPTURE(m);
      CAPTURE(trial);
      const std::uint32_t span = spans[trial % 5];
      const std::uint32_t base = span == 0xFFFFFFFEu ? 0u : trial % 2 == 0 ? 0u : 0xFFFFFFFEu - span;
      std::vector<std::uint32_t> src(m), dst(m + 32, 77u);
      for (auto& v : src) v = base + static_cast<std::uint32_t>(rng() % span);
      if (m >= 2 && trial % 3 == 0) {  // the span's both ends present: exactly span values
        src[0] = base;
        src[m - 1] = base + span - 1;
      }
      const int how = trial / 5 % 4;  // the dropped value: one of them, none, or a far one
      std::uint32_t drop = 0xFFFFFFF0u;
      if (m > 0 && how < 2) drop = src[rng() % m];
      if (m > 0 && how == 3) {
        drop = base > 0 ? 1u : 0xFFFFFFF0u;  // outside the span: widens it when listed
        src[rng() % m] = drop;
      }
      std::vector<std::uint32_t> expected;
      for (auto v : src)
        if (v != drop) expected.push_back(v);
      std::sort(expected.begin(), expected.end());
      const std::size_t kept = neighbour_rows::sort_list_avx512(src.data(), m, drop, dst.data());
      REQUIRE(kept == expected.size());
      CHECK(std::equal(expected.begin(), expected.end(), dst.begin()));
      CHECK(std::all_of(dst.begin() + kept, dst.end(), [](std::uint32_t v) { return v == 77u; }));
    }
}

// The unsorted counterpart (ListOrder::as_found): the entries other than the dropped one,
// in their order, and nothing stored past them (the next list's slot follows): every length
// 0-300 (whole vectors and tails), the dropped value present once, several times, or not.
TEST_CASE("copy_list_avx512 keeps the order and leaves out the dropped entries") {
  if (!__builtin_cpu_supports("x86-64-v4")) return;  // (the kernel needs the CPU)
  std::mt19937 rng(9);
  for (std::size_t m = 0; m <= 300; ++m)
    for (int how = 0; how < 3; ++how) {
      CAPTURE(m);
      CAPTURE(how);
      std::vector<std::uint32_t> src(m), dst(m + 32, 77u);
      for (auto& v : src) v = static_cast<std::uint32_t>(rng() % 50);  // repeats
      const std::uint32_t drop = how == 2 || m == 0 ? 1000u : src[rng() % m];
      if (how == 1)
        for (std::size_t i = 0; i < m; i += 7) src[i] = drop;
      std::vector<std::uint32_t> expected;
      for (auto v : src)
        if (v != drop) expected.push_back(v);
      const std::size_t kept = neighbour_rows::copy_list_avx512(src.data(), m, drop, dst.data());
      REQUIRE(kept == expected.size());
      CHECK(std::equal(expected.begin(), expected.end(), dst.begin()));
      CHECK(std::all_of(dst.begin() + kept, dst.end(), [](std::uint32_t v) { return v == 77u; }));
    }
}

// The AVX-512 wrap against Box::wrap, bit for bit (the exact band test wraps again with
// Box::wrap and must see the same coordinate): 1 to 3 dimensions, periodic and open ones
// mixed, lengths that are not exact in binary, values at and next to the faces, far images
// and random ones; counts that leave a scalar tail.
template <int D>
void check_wrap_avx512_bits() {
  std::mt19937 rng(3 + D);
  std::uniform_real_distribution<double> u(-50.0, 50.0);
  for (int trial = 0; trial < 40; ++trial) {
    Box<D> box;
    for (int d = 0; d < D; ++d) {
      box.lo[d] = -1.0 - 0.1 * d + 1e-3 * trial;
      box.hi[d] = box.lo[d] + 0.3 + 0.7 * double(trial % 5) / 3.0;
      box.periodic[d] = (trial >> d) % 4 != 3;
    }
    const std::size_t n = 1 + rng() % 200;
    std::vector<double> x(n * D), got(n * D), expected(n * D);
    for (std::size_t i = 0; i < x.size(); ++i) {
      const int d = static_cast<int>(i % D);
      const double L = box.length(d);
      switch (rng() % 6) {
        case 0: x[i] = box.lo[d]; break;
        case 1: x[i] = std::nextafter(box.hi[d], -1e300); break;
        case 2: x[i] = box.hi[d] + L * double(rng() % 7) - 3.0 * L; break;
        case 3: x[i] = std::nextafter(box.lo[d] + L * double(rng() % 5), -1e300); break;
        default: x[i] = u(rng);
      }
    }
    for (std::size_t i = 0; i < x.size(); ++i) expected[i] = box.wrap(x[i], static_cast<int>(i % D));
    neighbour_rows::wrap_avx512<D>(box, x.data(), x.size(), got.data());
    CHECK(std::memcmp(got.data(), expected.data(), x.size() * sizeof(double)) == 0);
  }
}

TEST_CASE("wrap_avx512 equals Box::wrap bit for bit") {
  if (!__builtin_cpu_supports("x86-64-v4")) return;
  check_wrap_avx512_bits<1>();
  check_wrap_avx512_bits<2>();
  check_wrap_avx512_bits<3>();
}

// The AVX-512 bounds against the portable loop's (h_max, h_min, max |x|, bad value), for
// every count from 0 to 40 (the masked tail): each bad value (an h of 0, -0, -1, +-inf or
// NaN; a coordinate of +-inf or +-NaN) at a random place, and the valid extremes (the
// largest double and a denormal, in h and in x), which must not read as bad.
template <int D>
void check_bounds_avx512() {
  std::mt19937 rng(11 + D);
  std::uniform_real_distribution<double> u(-3.0, 3.0), uh(0.01, 2.0);
  const double inf = std::numeric_limits<double>::infinity(), nan = std::numeric_limits<double>::quiet_NaN();
  const double big = std::numeric_limits<double>::max(), tiny = std::numeric_limits<double>::denorm_min();
  const double bad_h[] = {0.0, -0.0, -1.0, inf, -inf, nan};
  const double bad_x[] = {inf, -inf, nan, -nan};
  for (std::size_t n = 0; n <= 40; ++n)
    for (int trial = 0; trial < 16; ++trial) {
      // (the arrays one particle longer, its values huge: a read past n would show)
      std::vector<double> x((n + 1) * D), h(n + 1);
      for (auto& v : x) v = u(rng);
      for (auto& v : h) v = uh(rng);
      x[n * D] = 1e300;
      h[n] = 1e300;
      bool bad = false;
      if (n > 0) {
        if (trial >= 4 && trial < 10) {
          h[rng() % n] = bad_h[trial - 4];
          bad = true;
        } else if (trial >= 10 && trial < 14) {
          x[rng() % (n * D)] = bad_x[trial - 10];
          bad = true;
        } else if (trial == 14) {
          h[rng() % n] = big;
          x[rng() % (n * D)] = -big;
        } else if (trial == 15) {
          h[rng() % n] = tiny;
          x[rng() % (n * D)] = -tiny;
        }
      }
      double h_max = 0.0, h_min = inf, coord_max = 0.0;
      for (std::size_t a = 0; a < n; ++a) {
        h_max = std::max(h_max, h[a]);
        h_min = std::min(h_min, h[a]);
        for (int d = 0; d < D; ++d) coord_max = std::max(coord_max, std::abs(x[a * D + d]));
      }
      CAPTURE(n);
      CAPTURE(trial);
      const neighbour_rows::Bounds b = neighbour_rows::bounds_avx512<D>(x.data(), h.data(), n);
      REQUIRE(b.bad == bad);
      if (!bad) {
        CHECK(b.h_max == h_max);
        CHECK(b.h_min == h_min);
        CHECK(b.coord_max == coord_max);
      }
    }
}

TEST_CASE("bounds_avx512 equals the portable bounds and finds every bad value") {
  if (!__builtin_cpu_supports("x86-64-v4")) return;
  check_bounds_avx512<1>();
  check_bounds_avx512<2>();
  check_bounds_avx512<3>();
}

// The AVX-512 cell keys against the portable loop's formula (cell_lists.cpp), for counts
// 0 to 40, grids of 1 to 3000 bins per dimension and a dimension of zero extent,
// coordinates at the grid's faces, next to bin edges, -0, and outside it, near and far
// (clamped to the first or last bin); nothing past n is written.
template <int D>
void check_cell_keys_avx512() {
  std::mt19937 rng(17 + D);
  for (std::size_t n = 0; n <= 40; ++n)
    for (int trial = 0; trial < 8; ++trial) {
      double origin[D], inv_width[D], width[D];
      std::size_t fine[D];
      for (int d = 0; d < D; ++d) {
        fine[d] = trial == 0 ? 1 : 1 + rng() % (D == 3 ? 1500 : 3000);
        origin[d] = -0.7 + 0.1 * d;
        const double extent = 1.3 + 0.01 * trial;
        width[d] = extent / double(fine[d]);
        inv_width[d] = double(fine[d]) / extent;
        if (trial == 1 && d == D - 1) {  // a dimension of zero extent (cell_lists.cpp: 1 bin, inv_width 0)
          fine[d] = 1;
          width[d] = 0.0;
          inv_width[d] = 0.0;
        }
      }
      std::vector<double> w(n * D);
      for (std::size_t i = 0; i < w.size(); ++i) {
        const int d = static_cast<int>(i % D);
        const double edge = origin[d] + width[d] * double(rng() % (fine[d] + 1));
        switch (rng() % 7) {
          case 0: w[i] = edge; break;
          case 1: w[i] = std::nextafter(edge, -1e300); break;
          case 2: w[i] = std::nextafter(edge, 1e300); break;
          case 3: w[i] = origin[d] + (rng() % 2 ? -0.5 : 2.0); break;  // outside: clamped
          case 4: w[i] = rng() % 2 ? -1e300 : 1e300; break;             // far outside
          case 5: w[i] = -0.0; break;
          default: w[i] = origin[d] + width[d] * double(fine[d]) * std::uniform_real_distribution<double>(0, 1)(rng);
        }
      }
      std::vector<std::uint32_t> got(n + 8, 7u), expected(n + 8, 7u);
      for (std::size_t a = 0; a < n; ++a) {
        std::size_t id = 0;
        for (int d = D - 1; d >= 0; --d) {
          const double f = (w[a * D + d] - origin[d]) * inv_width[d];
          const double g = std::min(std::max(f, 0.0), double(fine[d] - 1));
          id = id * fine[d] + static_cast<std::size_t>(g);
        }
        expected[a] = static_cast<std::uint32_t>(id);
      }
      neighbour_rows::cell_keys_avx512<D>(w.data(), n, origin, inv_width, fine, got.data());
      CHECK(got == expected);
    }
}

TEST_CASE("cell_keys_avx512 equals the portable cell keys") {
  if (!__builtin_cpu_supports("x86-64-v4")) return;
  check_cell_keys_avx512<1>();
  check_cell_keys_avx512<2>();
  check_cell_keys_avx512<3>();
}

// Up to four lists sorted together (the search's batch): lengths drawn so that a batch has
// lists of the same and of different vector counts, in 16-bit lanes or not (a wide span),
// long ones (std::sort) among them; each must come out as std::sort puts it, and nothing is
// stored past its end. Every third batch has all its entries below 0xFFFF (a set of fewer
// particles: no pass for the lists' spans), up to 0xFFFE itself.
TEST_CASE("sort_lists_avx512 sorts each of up to four lists as std::sort does") {
  if (!__builtin_cpu_supports("x86-64-v4")) return;
  std::mt19937 rng(9);
  for (int trial = 0; trial < 4000; ++trial) {
    CAPTURE(trial);
    const int count = 1 + trial % 4;
    const bool narrow = trial % 3 == 0;
    std::vector<std::uint32_t> src[4], dst[4], expected[4];
    neighbour_rows::SortJob jobs[4];
    std::uint64_t index_end = 0;
    for (int k = 0; k < count; ++k) {
      const std::size_t m = trial % 7 == 0 ? rng() % 300 : 60 + rng() % 40;  // mostly 3 vectors
      const std::uint32_t span = narrow ? (rng() % 2 == 0 ? 0xFFFF : 2000)
                                        : rng() % 5 == 0 ? 0xFFFFFFFEu : rng() % 2 == 0 ? 0xFFFF : 2000;
      const std::uint32_t base = narrow ? (span == 0xFFFF ? 0u : rng() % (0xFFFF - span))
                                 : span == 0xFFFFFFFEu ? 0u : rng() % (0xFFFFFFFEu - span);
      src[k].resize(m);
      for (auto& v : src[k]) v = base + static_cast<std::uint32_t>(rng() % span);
      const std::uint32_t absent = narrow ? 0xFFFEu : 0xFFFFFFF0u;  // (may be present when narrow)
      const std::uint32_t drop = m > 0 && rng() % 4 != 0 ? src[k][rng() % m] : absent;
      for (auto v : src[k]) {
        if (v != drop) expected[k].push_back(v);
        index_end = std::max<std::uint64_t>(index_end, std::uint64_t{v} + 1);
      }
      index_end = std::max<std::uint64_t>(index_end, std::uint64_t{drop} + 1);
      std::sort(expected[k].begin(), expected[k].end());
      dst[k].assign(m + 32, 77u);
      jobs[k] = {src[k].data(), m, drop, dst[k].data()};
    }
    if (narrow) REQUIRE(index_end <= 0xFFFFu);
    neighbour_rows::sort_lists_avx512(jobs, count, index_end);
    for (int k = 0; k < count; ++k) {
      CAPTURE(k);
      REQUIRE(jobs[k].kept == expected[k].size());
      CHECK(std::equal(expected[k].begin(), expected[k].end(), dst[k].begin()));
      CHECK(std::all_of(dst[k].begin() + std::ptrdiff_t(jobs[k].kept), dst[k].end(),
                        [](std::uint32_t v) { return v == 77u; }));
    }
  }
}
#endif

// The build's block of short-lived arrays: below kArenaMapMin from malloc, above mapped (on
// a 2 MiB boundary on Linux, so that huge pages can back it). Every piece is 64-byte
// aligned, inside the block, disjoint from the others and writable; asking past the room
// throws and leaves the block usable; a new reserve replaces the block.
TEST_CASE("BuildArena: aligned disjoint pieces within the room asked for") {
  using detail::BuildArena;
  BuildArena arena;
  for (std::size_t room : {std::size_t{0}, std::size_t{1000}, BuildArena::kArenaMapMin - 64,
                           BuildArena::kArenaMapMin, std::size_t{5} << 20}) {
    CAPTURE(room);
    const std::size_t pieces = 3, each = room / pieces / sizeof(double);
    arena.reserve(room + pieces * 64);
    std::vector<double*> got;
    for (std::size_t k = 0; k < pieces; ++k) {
      double* p = arena.take<double>(each);
      CHECK(reinterpret_cast<std::uintptr_t>(p) % 64 == 0);
      for (std::size_t i = 0; i < each; ++i) p[i] = double(k * each + i);
      got.push_back(p);
    }
    std::size_t page_break_room = 0;  // (a mapped block has 2 MiB more, for a page break)
#if defined(__linux__)
    if (room + pieces * 64 >= BuildArena::kArenaMapMin) {
      CHECK(reinterpret_cast<std::uintptr_t>(got[0]) % (std::size_t{2} << 20) == 0);
      page_break_room = std::size_t{2} << 20;
    }
#endif
    bool intact = true;  // (a piece overlapping another would have been overwritten)
    for (std::size_t k = 0; k < pieces; ++k)
      for (std::size_t i = 0; i < each; ++i) intact &= got[k][i] == double(k * each + i);
    CHECK(intact);
    CHECK_THROWS_AS(arena.take<char>(room + pieces * 64 + page_break_room + 1), std::logic_error);
    CHECK_NOTHROW(arena.take<char>(0));
  }
  arena.release();
  arena.release();  // (twice is fine)
  arena.reserve(100);
  CHECK(arena.take<char>(100) != nullptr);
}

// A page break after 2 MiB or more of pieces: the next piece starts on a 2 MiB boundary of
// the mapped block, and discard_front() gives the earlier pieces' pages back (on Linux they
// then read as fresh zero pages) while the later ones keep their contents. Before 2 MiB, or
// from malloc, a page break changes nothing and discard_front() keeps everything.
TEST_CASE("BuildArena: a page break, and the pages before it given back") {
  using detail::BuildArena;
  constexpr std::size_t kHuge = std::size_t{2} << 20;
  BuildArena arena;
  arena.reserve(kHuge + 4096 + 3 * 64);  // (+ the 2 MiB a mapping adds for the break)
  auto* front = arena.take<std::uint32_t>(kHuge / 4 + 100);  // a little over one 2 MiB page
  std::fill_n(front, kHuge / 4 + 100, 7u);
  arena.page_break();
  auto* back = arena.take<std::uint32_t>(1000);
  std::fill_n(back, 1000, 9u);
#if defined(__linux__)
  CHECK(reinterpret_cast<std::uintptr_t>(back) % kHuge == 0);
  CHECK(reinterpret_cast<char*>(back) - reinterpret_cast<char*>(front) == std::ptrdiff_t(2 * kHuge));
#endif
  arena.discard_front();
  CHECK(std::all_of(back, back + 1000, [](std::uint32_t v) { return v == 9u; }));
#if defined(__linux__)
  CHECK(std::all_of(front, front + kHuge / 4 + 100, [](std::uint32_t v) { return v == 0u; }));
#endif

  arena.reserve(kHuge + 4 * 64);  // the pieces before the break fill no page: nothing moves
  auto* small = arena.take<std::uint32_t>(1000);
  std::fill_n(small, 1000, 5u);
  arena.page_break();
  auto* next = arena.take<std::uint32_t>(10);
  CHECK(reinterpret_cast<char*>(next) - reinterpret_cast<char*>(small) == 4032);  // 4000 rounded to 64
  arena.discard_front();
  CHECK(std::all_of(small, small + 1000, [](std::uint32_t v) { return v == 5u; }));
}

// finish() keeps a mapped block that used one huge page at most, and the next reserve()
// that fits reuses it (the old contents show through: nothing was mapped or zeroed afresh);
// a block that used more, or one from malloc, is given back (a new mapping reads zero).
TEST_CASE("BuildArena: finish() keeps a block of one huge page for the next build") {
#if defined(__linux__)
  using detail::BuildArena;
  constexpr std::size_t kHuge = std::size_t{2} << 20;
  BuildArena arena;
  arena.reserve(8 * kHuge, kHuge / 2);  // a large bound, half a huge page likely
  auto* used = arena.take<std::uint32_t>(kHuge / 8);
  std::fill_n(used, kHuge / 8, 42u);
  arena.finish();
  arena.reserve(8 * kHuge, kHuge / 2);
  auto* again = arena.take<std::uint32_t>(kHuge / 8);
  CHECK(again == used);
  CHECK(std::all_of(again, again + kHuge / 8, [](std::uint32_t v) { return v == 42u; }));

  auto* more = arena.take<std::uint32_t>(kHuge / 2);  // now past one huge page
  std::fill_n(more, kHuge / 2, 43u);
  arena.finish();
  arena.reserve(8 * kHuge, kHuge / 2);
  auto* fresh = arena.take<std::uint32_t>(kHuge / 8 + kHuge / 2);
  CHECK(std::all_of(fresh, fresh + kHuge / 8 + kHuge / 2, [](std::uint32_t v) { return v == 0u; }));
  arena.release();
#endif
}

// Does build() take the AVX-512 search, which sorts each list into its slot? (As
// simd_dispatch.hpp decides: compiled in, the CPU runs x86-64-v4, SPMODE_PORTABLE_SIMD unset.)
bool slot_search_expected() {
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && !defined(SPMODE_NO_AVX512)
  const char* portable = std::getenv("SPMODE_PORTABLE_SIMD");
  return __builtin_cpu_supports("x86-64-v4") && !(portable && *portable && std::string(portable) != "0");
#else
  return false;
#endif
}

// Rebuilds of one list whose neighbour counts grow a little (lists outgrow their slots and
// wait in the overflow), a lot (the slots are laid out afresh and searched again), shrink
// (the slots shrink) and whose particle count changes: every build equals brute force,
// with one h for all and with h spread, on 1 and 3 threads. Each step's expected path
// (NeighbourBuildTimings::searches, lists_moved) is checked where the AVX-512 search runs.
TEST_CASE("NeighbourList: rebuilds as lists grow and shrink (the AVX-512 search's slots)") {
  const Box<3> box = make_box<3>({true, true, true});
  const std::size_t n = 3000;
  const double h0 = h_for_neighbours<3>(double(n), box.volume(), 25.0);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Particles base;
  for (std::size_t a = 0; a < n; ++a) {
    for (int d = 0; d < 3; ++d) base.x.push_back(box.lo[d] + u(rng) * box.length(d));
    base.h.push_back(h0);
  }
  const bool slots = slot_search_expected();
  const int saved = omp_get_max_threads();
  for (bool spread : {false, true})
    for (int threads : {1, 3}) {
      CAPTURE(spread);
      CAPTURE(threads);
      omp_set_num_threads(threads);
      Particles p = base;
      if (spread)
        for (double& h : p.h) h = h0 * (0.7 + 0.6 * u(rng));
      // Both orders, built in turn at each state, through layouts, overflows and moves
      // alike (which thread overflows, and so whether a second search runs, may change with
      // the rows each thread took: only the lists are compared between them).
      NeighbourList<3> list(box, kSupport, 0.1 * h0), found(box, kSupport, 0.1 * h0);
      found.set_order(ListOrder::as_found);
      auto use_search = [&](NeighbourSearch search) {
        set_search(list, search);
        set_search(found, search);
      };
      use_search(NeighbourSearch::cells);
      // Positions squeezed toward the lower corner by s (density up by 1 / s^3).
      auto squeeze = [&](double s) {
        Particles q = p;
        for (std::size_t a = 0; a < q.h.size(); ++a)
          for (int d = 0; d < 3; ++d) q.x[a * 3 + d] = box.lo[d] + s * (p.x[a * 3 + d] - box.lo[d]);
        return q;
      };
      auto build_and_check = [&](const Particles& q) {
        const auto brute = brute_force_neighbours<3>(box, q.x, q.h, kSupport, 0.1 * h0);
        list.build(q.x, q.h);
        check_csr_matches(list, brute);
        found.build(q.x, q.h);
        check_csr_matches(found, brute);
        return list.last_timings();
      };
      NeighbourBuildTimings first = build_and_check(p);
      CHECK(first.searches == (slots ? 2 : 1));  // a first build counts, then sorts into slots
      // 15 particles moved into a ball of radius h0 around particle 0: the lists near it
      // outgrow their slots, few enough to wait in the overflow (the lists move up).
      Particles clump = p;
      for (std::size_t a = 1; a <= 15; ++a)
        for (int d = 0; d < 3; ++d) clump.x[a * 3 + d] = p.x[d] + h0 * (u(rng) - 0.5);
      const NeighbourBuildTimings grown = build_and_check(clump);
      CAPTURE(grown.searches);
      if (slots) CHECK((grown.searches == 1 && grown.lists_moved));
      for (double s = 0.985; s > 0.93; s -= 0.015) build_and_check(squeeze(s));  // +5 % neighbours a step
      const NeighbourBuildTimings jump = build_and_check(squeeze(0.6));  // 4.6 x the neighbours
      if (slots) CHECK(jump.searches == 2);
      const NeighbourBuildTimings back = build_and_check(p);  // the slots shrink
      if (slots) CHECK((back.searches == 1 && back.lists_moved));
      const NeighbourBuildTimings same = build_and_check(p);  // unchanged: nothing moves
      if (slots) CHECK((same.searches == 1 && !same.lists_moved));
      Particles fewer = p;
      fewer.x.resize(3 * (n - 100));
      fewer.h.resize(n - 100);
      const NeighbourBuildTimings recount = build_and_check(fewer);
      CHECK(recount.searches == (slots ? 2 : 1));
      use_search(NeighbourSearch::kd_tree);  // packed lists, no room: laid out afresh after
      build_and_check(fewer);
      use_search(NeighbourSearch::cells);
      const NeighbourBuildTimings after_tree = build_and_check(fewer);
      CHECK(after_tree.searches == (slots ? 2 : 1));
    }
  omp_set_num_threads(saved);
}

// ListOrder::as_found: the same neighbours as ascending, in the AVX-512 search's own order
// (its windows in turn: some lists not ascending, or the option would not skip the sort);
// the portable search and the k-d tree give ascending lists either way. One list object
// switched between the orders rebuilds into its slots in the order asked for.
TEST_CASE("NeighbourList: as_found lists hold the ascending lists' neighbours in the search's order") {
  const Box<3> box = make_box<3>({true, false, true});
  const double h0 = h_for_neighbours<3>(3000, box.volume(), 40.0);
  const Particles p = awkward_particles<3>(box, 3000, h0, 17);
  for (NeighbourSearch search : kSearches) {
    CAPTURE(static_cast<int>(search));
    NeighbourList<3> sorted(box, kSupport, 0.1 * h0), found(box, kSupport, 0.1 * h0);
    set_search(sorted, search);
    set_search(found, search);
    found.set_order(ListOrder::as_found);
    sorted.build(p.x, p.h);
    found.build(p.x, p.h);
    REQUIRE(found.size() == sorted.size());
    CHECK(found.total_pairs() == sorted.total_pairs());
    std::size_t unsorted = 0;
    for (std::size_t a = 0; a < found.size(); ++a) {
      std::vector<std::uint32_t> got(found.of(a).begin(), found.of(a).end());
      unsorted += !std::is_sorted(got.begin(), got.end());
      std::sort(got.begin(), got.end());
      REQUIRE(got == std::vector<std::uint32_t>(sorted.of(a).begin(), sorted.of(a).end()));
    }
    if (search == NeighbourSearch::cells && slot_search_expected()) CHECK(unsorted > found.size() / 2);
    else CHECK(unsorted == 0);
    // Switched: the as_found list sorts at its next build, the ascending one stops sorting.
    found.set_order(ListOrder::ascending);
    sorted.set_order(ListOrder::as_found);
    found.build(p.x, p.h);
    sorted.build(p.x, p.h);
    std::size_t unsorted_after = 0;
    for (std::size_t a = 0; a < found.size(); ++a) {
      REQUIRE(std::is_sorted(found.of(a).begin(), found.of(a).end()));
      unsorted_after += !std::is_sorted(sorted.of(a).begin(), sorted.of(a).end());
    }
    CHECK(unsorted_after == unsorted);
  }
}

// A rebuild takes the last build's row order for its binning (cell_lists.cpp): the lists,
// as_found ones entry for entry, must be those of a fresh list at the same positions. A
// lattice (many equal x_0, where only the tie-break by index decides the rows' order), half
// of it jittered; the first build at other positions: jittered otherwise, or the lattice.
TEST_CASE("NeighbourList: a rebuild's lists do not depend on the positions of the last build") {
  constexpr int m = 14;
  const double dx = 1.0 / m;
  const Box<3> box = cube<3>(1.0, true);
  auto jittered = [&](unsigned seed, int every) {
    Particles p = lattice<3>(m, dx, 1.2 * dx);
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-0.2 * dx, 0.2 * dx);
    for (std::size_t a = 0; a < p.h.size(); a += every)
      for (int d = 0; d < 3; ++d) p.x[a * 3 + d] += u(rng);
    return p;
  };
  const Particles now = jittered(3, 2);
  for (const Particles& before : {jittered(4, 1), lattice<3>(m, dx, 1.2 * dx)}) {
    NeighbourList<3> fresh(box, kSupport, 0.1 * dx), rebuilt(box, kSupport, 0.1 * dx);
    fresh.set_order(ListOrder::as_found);
    rebuilt.set_order(ListOrder::as_found);
    rebuilt.build(before.x, before.h);
    rebuilt.build(now.x, now.h);
    fresh.build(now.x, now.h);
    REQUIRE(rebuilt.size() == fresh.size());
    for (std::size_t a = 0; a < fresh.size(); ++a)
      REQUIRE(std::equal(fresh.of(a).begin(), fresh.of(a).end(), rebuilt.of(a).begin(), rebuilt.of(a).end()));
    check_csr_matches(fresh, brute_force_neighbours<3>(box, now.x, now.h, kSupport, 0.1 * dx));
  }
}

namespace {

// Left-hand side of the skin rule (S), computed here in the same order as the library so
// the comparison with the skin is exact: 2 max|x - x0| + support max(0, h - h0).
double skin_bound(const Box<3>& box, const std::vector<double>& x, const std::vector<double>& x0,
                  const std::vector<double>& h, const std::vector<double>& h0) {
  double max_move_sq = 0.0, max_dh = 0.0;
  for (std::size_t a = 0; a < h.size(); ++a) {
    double dx[3];
    for (int d = 0; d < 3; ++d) dx[d] = x[a * 3 + d] - x0[a * 3 + d];
    box.min_image(dx);
    max_move_sq = std::max(max_move_sq, dx[0] * dx[0] + dx[1] * dx[1] + dx[2] * dx[2]);
    max_dh = std::max(max_dh, h[a] - h0[a]);
  }
  return 2.0 * std::sqrt(max_move_sq) + kSupport * max_dh;
}

// Every true neighbour (no skin) at (x, h) is in the list.
bool contains_true_neighbours(const NeighbourList<3>& list, const Box<3>& box,
                              const std::vector<double>& x, const std::vector<double>& h) {
  const auto truth = brute_force_neighbours<3>(box, x, h, kSupport, 0.0);
  for (std::size_t a = 0; a < truth.size(); ++a) {
    const auto have = list.of(a);
    if (!std::includes(have.begin(), have.end(), truth[a].begin(), truth[a].end())) return false;
  }
  return true;
}

}  // namespace

TEST_CASE("NeighbourList skin rule: rebuilt exactly when the bound is exceeded") {
  const Box<3> box = make_box<3>({true, true, false});
  const std::size_t n = 400;
  const double h0 = h_for_neighbours<3>(n, box.volume(), 20.0);
  Particles p = awkward_particles<3>(box, n, h0, 5);
  const double skin = 0.4 * h0;
  NeighbourList<3> list(box, kSupport, skin);
  CHECK(list.needs_rebuild(p.x, p.h));  // never built
  CHECK(list.update(p.x, p.h));
  CHECK(list.rebuild_count() == 1);
  std::vector<double> x0 = p.x, h0s = p.h;

  std::mt19937_64 rng(99);
  std::normal_distribution<double> gauss(0.0, 1.0);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int rebuilds = 0, reuses = 0;
  for (int step = 0; step < 120; ++step) {
    // Random moves of all particles, every tenth step a "saturating" one close to the skin,
    // plus random h changes (growth uses skin, shrinking must not).
    const double size = step % 10 == 9 ? 0.3 * skin : 0.03 * skin;
    for (double& xi : p.x) xi += size * gauss(rng);
    for (double& hi : p.h) hi *= 1.0 + 0.004 * (unit(rng) - 0.45);
    const double bound = skin_bound(box, p.x, x0, p.h, h0s);
    CAPTURE(step);
    CHECK(list.skin_used(p.x, p.h) == bound);
    const bool expect_rebuild = bound > skin;
    REQUIRE(list.needs_rebuild(p.x, p.h) == expect_rebuild);
    const std::size_t before = list.rebuild_count();
    const double seconds_before = list.total_build_seconds();
    CHECK(list.update(p.x, p.h) == expect_rebuild);
    CHECK(list.rebuild_count() == before + (expect_rebuild ? 1 : 0));
    if (expect_rebuild) CHECK(list.total_build_seconds() > seconds_before);  // a build takes time
    else CHECK(list.total_build_seconds() == seconds_before);
    if (expect_rebuild) {
      ++rebuilds;
      x0 = p.x;
      h0s = p.h;
      check_csr_matches(list, brute_force_neighbours<3>(box, p.x, p.h, kSupport, skin));
    } else {
      ++reuses;
      CHECK(contains_true_neighbours(list, box, p.x, p.h));
    }
  }
  // The walk must exercise both branches several times.
  CHECK(rebuilds >= 3);
  CHECK(reuses >= 20);
}

TEST_CASE("NeighbourList skin rule: the threshold, h growth, and periodic wrapping") {
  const Box<3> box = make_box<3>({true, true, true});
  const std::size_t n = 600;
  const double h0 = h_for_neighbours<3>(n, box.volume(), 20.0);
  Particles p = awkward_particles<3>(box, n, h0, 6);
  const double skin = 0.5 * h0;
  NeighbourList<3> list(box, kSupport, skin);
  list.build(p.x, p.h);
  const std::vector<double> x0 = p.x, h_start = p.h;

  // One particle moved by half the skin, just below and just above (relative 1e-9, far
  // above the round-off of the bound).
  std::vector<double> x = x0;
  x[3 * 7 + 1] += 0.5 * skin * (1 - 1e-9);
  CHECK_FALSE(list.needs_rebuild(x, p.h));
  CHECK(contains_true_neighbours(list, box, x, p.h));
  x[3 * 7 + 1] = x0[3 * 7 + 1] + 0.5 * skin * (1 + 1e-9);
  CHECK(list.needs_rebuild(x, p.h));

  // h growth alone: support * dh against the skin.
  std::vector<double> h = h_start;
  h[11] += skin / kSupport * (1 - 1e-9);
  CHECK_FALSE(list.needs_rebuild(x0, h));
  CHECK(contains_true_neighbours(list, box, x0, h));
  h[11] = h_start[11] + skin / kSupport * (1 + 1e-9);
  CHECK(list.needs_rebuild(x0, h));
  // Shrinking h uses no skin.
  h = h_start;
  for (double& hi : h) hi *= 0.5;
  CHECK_FALSE(list.needs_rebuild(x0, h));

  // Whole box lengths are no move; crossing a face by a little is a little move.
  x = x0;
  for (int d = 0; d < 3; ++d) x[3 * 2 + d] += (d + 1) * box.length(d);
  CHECK(list.skin_used(x, p.h) < 1e-12);  // round-off of (d + 1) L
  CHECK_FALSE(list.needs_rebuild(x, p.h));
  std::vector<double> x_face = x0;
  x_face[0] = box.lo[0] + 0.01 * skin;  // particle 0 sits just inside lo ...
  list.build(x_face, p.h);
  std::vector<double> x_moved = x_face;
  x_moved[0] = box.hi[0] - 0.01 * skin;  // ... and reappears just inside hi: moved 0.02 skin
  CHECK(list.skin_used(x_moved, p.h) == doctest::Approx(0.04 * skin).epsilon(1e-6));
  CHECK_FALSE(list.needs_rebuild(x_moved, p.h));
  CHECK(contains_true_neighbours(list, box, x_moved, p.h));

  // A different particle count always needs a rebuild.
  x.resize(x.size() - 3);
  h.resize(h.size() - 1);
  CHECK(list.needs_rebuild(x, h));
}

TEST_CASE("NeighbourList: automatic search, cells unless the grid would be too sparse") {
  // A cloud in an open box: cells. The same cloud with one particle 1e6 box lengths away:
  // the cell grid would need ~1e6 cells per particle, so the tree; forcing cells then
  // coarsens the grid (wider cells), and both still equal brute force.
  const Box<3> box = make_box<3>({false, false, false});
  const double h0 = h_for_neighbours<3>(300, box.volume(), 20.0);
  Particles p = awkward_particles<3>(box, 300, h0, 17);
  NeighbourList<3> list(box, kSupport, 0.0);
  list.build(p.x, p.h);
  CHECK(last_search(list) == NeighbourSearch::cells);
  check_csr_matches(list, brute_force_neighbours<3>(box, p.x, p.h, kSupport, 0.0));
  p.x[0] += 1e6;
  const auto brute = brute_force_neighbours<3>(box, p.x, p.h, kSupport, 0.0);
  CHECK(brute[0].empty());
  list.build(p.x, p.h);
  CHECK(last_search(list) == NeighbourSearch::kd_tree);
  check_csr_matches(list, brute);
  set_search(list, NeighbourSearch::cells);
  list.build(p.x, p.h);
  CHECK(last_search(list) == NeighbourSearch::cells);
  check_csr_matches(list, brute);
}

TEST_CASE("NeighbourList: cells on a tiny periodic box (1 and 2 cells per dimension)") {
  // Periodic lengths just over 2 and 3.5 search radii: 1 and 2 cells in a dimension, where
  // the 3 neighbouring cells are the same cell seen through different images.
  for (double cells_per_length : {2.05, 3.5}) {
    CAPTURE(cells_per_length);
    Box<2> box = cube<2>(1.0, true);
    const double range = 1.0 / cells_per_length;
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> unit(0.0, 1.0);
    Particles p;
    for (int i = 0; i < 60; ++i) {
      p.x.push_back(unit(rng));
      p.x.push_back(unit(rng) + 2.0);  // unwrapped
      p.h.push_back(range / kSupport * (0.6 + 0.4 * unit(rng)));
    }
    p.h[5] = range / kSupport;  // the largest h sets the radius
    for (NeighbourSearch search : kSearches) {
      NeighbourList<2> list(box, kSupport, 0.0);
      set_search(list, search);
      list.build(p.x, p.h);
      check_csr_matches(list, brute_force_neighbours<2>(box, p.x, p.h, kSupport, 0.0));
    }
  }
}

namespace {

// Random particles in a box whose lengths are `lengths` search radii (support * h_max +
// skin), h in [0.6, 1] of the largest, positions unwrapped by whole box lengths in
// periodic dimensions; checks the cell list against brute force with thread counts 1, 2,
// 3 and 5 (n >= 2000 builds threaded).
template <int D>
void check_rows(std::array<double, D> lengths, std::array<bool, D> periodic, std::size_t n,
                unsigned seed) {
  const double range = 0.1;
  Box<D> box;
  for (int d = 0; d < D; ++d) {
    box.lo[d] = -0.2;
    box.hi[d] = -0.2 + lengths[d] * range;
    box.periodic[d] = periodic[d];
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  std::uniform_int_distribution<int> images(-2, 2);
  Particles p;
  std::vector<double> f(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int d = 0; d < D; ++d)
      p.x.push_back(box.lo[d] + box.length(d) * unit(rng) +
                    (periodic[d] ? images(rng) * box.length(d) : 0.0));
    f[i] = 0.6 + 0.4 * unit(rng);
  }
  f[1] = 1.0;
  for (const bool uniform_h : {false, true})
  for (double skin : {0.0, 0.01}) {
    CAPTURE(uniform_h);
    CAPTURE(skin);
    if (uniform_h) f.assign(n, 1.0);  // one h for all: the uniform variant of the AVX-512 search
    p.h.resize(n);
    for (std::size_t i = 0; i < n; ++i) p.h[i] = (range - skin) / kSupport * f[i];
    const auto brute = brute_force_neighbours<D>(box, p.x, p.h, kSupport, skin);
    const int saved = omp_get_max_threads();
    for (int threads : {1, 2, 3, 5}) {
      CAPTURE(threads);
      omp_set_num_threads(threads);
      NeighbourList<D> list(box, kSupport, skin);
      set_search(list, NeighbourSearch::cells);
      list.build(p.x, p.h);
      check_csr_matches(list, brute);
      if (threads == 2) {
        list.build(p.x, p.h);  // a rebuild (released buffers) gives the same lists
        check_csr_matches(list, brute);
      }
    }
    omp_set_num_threads(saved);
  }
}

}  // namespace

TEST_CASE("NeighbourList: cell-list rows in tiny and thin boxes, threaded") {
  // Rows: bins of >= radius / 2 in dimensions 1, 2 (4 bins in a periodic length just over 2
  // radii, where offsets -2 and +2 are the same row through two images), x_0 sorted with
  // ghosts of the far face (a periodic x_0 length just over 2 radii makes a particle a
  // ghost at both ends).
  SUBCASE("3D periodic, 2.05 x 2.6 x 3.5 radii") {
    check_rows<3>({2.05, 2.6, 3.5}, {true, true, true}, 2000, 41);
  }
  SUBCASE("3D periodic, 3.5 x 2.05 x 2.3 radii") {
    check_rows<3>({3.5, 2.05, 2.3}, {true, true, true}, 2000, 42);
  }
  SUBCASE("3D mixed, open dimensions thinner than a bin") {
    check_rows<3>({2.2, 0.3, 4.5}, {true, false, true}, 2000, 43);
    check_rows<3>({0.2, 3.1, 0.4}, {false, true, false}, 2000, 44);
  }
  SUBCASE("2D and 1D") {
    check_rows<2>({2.05, 7.3}, {true, true}, 2000, 45);
    check_rows<2>({9.5, 2.1}, {false, true}, 2000, 46);
    check_rows<1>({2.05}, {true}, 2000, 47);
    check_rows<1>({40.0}, {false}, 2000, 48);
  }
}

TEST_CASE("NeighbourList: forced cells, coarsened to 2 bins in the periodic dimensions") {
  // Periodic x, y; an outlier far out in the open z makes the grid coarsen (forced cells)
  // down to 1 cell per dimension: 2 bins per periodic dimension, each wider than a radius.
  const Box<3> box = make_box<3>({true, true, false});
  const double h0 = h_for_neighbours<3>(300, box.volume(), 20.0);
  Particles p = awkward_particles<3>(box, 300, h0, 19);
  p.x[2] += 1e9;
  p.x[5] -= 1e9;
  const auto brute = brute_force_neighbours<3>(box, p.x, p.h, kSupport, 0.0);
  NeighbourList<3> list(box, kSupport, 0.0);
  set_search(list, NeighbourSearch::cells);
  list.build(p.x, p.h);
  CHECK(last_search(list) == NeighbourSearch::cells);
  check_csr_matches(list, brute);
}

TEST_CASE("NeighbourList: periodic box too small for the search radius") {
  const Box<3> box = cube<3>(1.0, true);
  const std::vector<double> x = {0.1, 0.2, 0.3, 0.6, 0.6, 0.6};
  NeighbourList<3> list(box, kSupport, 0.05);
  // support * h_max + skin = 2 * 0.25 + 0.05 = 0.55 > L / 2.
  CHECK_THROWS_AS(list.build(x, std::vector<double>{0.1, 0.25}), std::invalid_argument);
  // 2 * 0.2 + 0.05 = 0.45 < L / 2: fine.
  CHECK_NOTHROW(list.build(x, std::vector<double>{0.1, 0.2}));
  // An open dimension has no such limit.
  Box<3> mixed = box;
  mixed.periodic = {true, false, false};
  NeighbourList<3> open_yz(mixed, kSupport, 0.05);
  mixed.hi[0] = 5.0;
  NeighbourList<3> long_x(mixed, kSupport, 0.05);
  CHECK_NOTHROW(long_x.build(x, std::vector<double>{0.1, 0.25}));
  CHECK_THROWS_AS(open_yz.build(x, std::vector<double>{0.1, 0.25}), std::invalid_argument);
}

TEST_CASE("NeighbourList: bad input names the problem") {
  const Box<2> box = cube<2>(1.0, true);
  NeighbourList<2> list(box, kSupport, 0.0);
  const std::vector<double> x = {0.1, 0.2, 0.3, 0.4};
  CHECK_THROWS_AS(list.build(std::vector<double>{0.1, 0.2, 0.3}, std::vector<double>{0.1}),
                  std::invalid_argument);
  CHECK_THROWS_AS(list.build(x, std::vector<double>{0.1}), std::invalid_argument);
  CHECK_THROWS_WITH_AS(list.build(x, std::vector<double>{0.1, 0.0}),
                       doctest::Contains("particle 1"), std::invalid_argument);
  std::vector<double> x_nan = x;
  x_nan[2] = std::numeric_limits<double>::quiet_NaN();
  CHECK_THROWS_WITH_AS(list.build(x_nan, std::vector<double>{0.1, 0.1}),
                       doctest::Contains("particle 1"), std::invalid_argument);
  CHECK_THROWS_AS(NeighbourList<2>(box, 0.0, 0.0), std::invalid_argument);
  CHECK_THROWS_AS(NeighbourList<2>(box, kSupport, -0.1), std::invalid_argument);
  // Empty particle set: a valid, empty list.
  list.build(std::vector<double>{}, std::vector<double>{});
  CHECK(list.size() == 0);
  CHECK(list.total_pairs() == 0);
}

// A bad value in a later block of the bounds' pass (blocks of 1024 particles), serial and
// (from 65 536 particles) parallel, on 2 threads: the build names that particle, and the
// lists of the build before stay as they were.
TEST_CASE("NeighbourList: a bad value far into a large set names its particle") {
  const int saved = omp_get_max_threads();
  omp_set_num_threads(2);
  const Box<3> box = make_box<3>({true, true, true});
  for (std::size_t n : {std::size_t{5000}, std::size_t{70001}}) {
    const double h0 = h_for_neighbours<3>(n, box.volume(), 12.0);
    const Particles p = awkward_particles<3>(box, n, h0, 13);
    NeighbourList<3> list(box, kSupport, 0.1 * h0);
    list.build(p.x, p.h);
    const std::size_t m = p.h.size(), pairs = list.total_pairs();  // (awkward_particles adds some)
    for (std::size_t at : {m / 2, m - 1})
      for (int where = 0; where < 2; ++where) {
        CAPTURE(n);
        CAPTURE(at);
        CAPTURE(where);
        std::vector<double> x = p.x, h = p.h;
        if (where == 0) h[at] = std::numeric_limits<double>::quiet_NaN();
        else x[at * 3 + 2] = -std::numeric_limits<double>::infinity();
        CHECK_THROWS_WITH_AS(list.build(x, h), doctest::Contains(doctest::String((": particle " + std::to_string(at) + " ").c_str())),
                             std::invalid_argument);
        CHECK(list.size() == m);  // (the checks come before the build touches the lists)
        CHECK(list.total_pairs() == pairs);
      }
  }
  omp_set_num_threads(saved);
}
