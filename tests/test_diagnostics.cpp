// Global diagnostics of a state (diagnostics.hpp): the sums the time series writes, on
// states of a few particles whose values are known by hand, on one process and reduced
// over two.
#include <doctest/doctest.h>

#include <algorithm>
#include <barrier>
#include <cmath>
#include <span>
#include <thread>
#include <vector>

#include "spmode/run/diagnostics.hpp"

using namespace spmode;

TEST_CASE("diagnostics: energies, momentum, max |v| and the rms of each velocity component") {
  // 1D, isothermal c = 1, masses 1 and 2, rho = 1 and e (so c^2 ln rho = 0 and 1);
  // v_a = (3, 4, 0), v_b = (0, 0, 1); B/rho = (1, 0, 0) for both (B = rho (1, 0, 0)).
  // All sums are of a few exact terms: equal to round-off (1e-15 relative).
  StateLayout layout{1, 2, false};
  PhysicsOptions physics;
  physics.cs = 1.0;
  physics.induction = Induction::b_over_rho;
  std::vector<double> y(layout.size(), 0.0);
  double* v = y.data() + layout.offset(Block::velocity);
  double* b = y.data() + layout.offset(Block::magnetic);
  v[0] = 3, v[1] = 4, v[5] = 1;
  b[0] = b[3] = 1.0;
  const std::vector<double> masses{1.0, 2.0};
  ParticleFields fields;
  fields.rho = {1.0, std::exp(1.0)};
  fields.divb_err = {0.1, 0.3};
  const auto d = compute_diagnostics(layout, physics, y, masses, fields);
  CHECK(d.kinetic == doctest::Approx(0.5 * 25 + 0.5 * 2 * 1).epsilon(1e-15));
  CHECK(d.thermal == doctest::Approx(2.0).epsilon(1e-15));                      // 1 ln 1 + 2 ln e
  CHECK(d.magnetic == doctest::Approx(0.5 + 0.5 * 2 * std::exp(1.0)).epsilon(1e-15));  // m rho / 2
  CHECK(d.momentum[0] == 3.0);
  CHECK(d.momentum[1] == 4.0);
  CHECK(d.momentum[2] == 2.0);
  CHECK(d.vmax == 5.0);
  CHECK(d.vrms[0] == doctest::Approx(std::sqrt(4.5)).epsilon(1e-15));
  CHECK(d.vrms[1] == doctest::Approx(std::sqrt(8.0)).epsilon(1e-15));
  CHECK(d.vrms[2] == doctest::Approx(std::sqrt(0.5)).epsilon(1e-15));
  CHECK(d.divb_err_mean == doctest::Approx(0.2).epsilon(1e-15));
  CHECK(d.divb_err_max == 0.3);
}

TEST_CASE("diagnostics: h|div B|/|B| counts an unmagnetised particle as 0") {
  // Three particles, B = 1, 1e-9 and 1e-11 along x (B form, rho = 1), ratios 0.1, 0.2 and
  // 1e9 (what a 1e-11 field's round-off divergence gives). Only the last lies below 1e-10
  // of the largest |B|: mean (0.1 + 0.2 + 0)/3, max 0.2. Without the floor the mean would
  // be 3e8 and the max 1e9.
  StateLayout layout{1, 3, false};
  PhysicsOptions physics;
  physics.induction = Induction::b;
  std::vector<double> y(layout.size(), 0.0);
  double* b = y.data() + layout.offset(Block::magnetic);
  b[0] = 1.0, b[3] = 1e-9, b[6] = 1e-11;
  const std::vector<double> masses{1.0, 1.0, 1.0};
  ParticleFields fields;
  fields.rho = {1.0, 1.0, 1.0};
  fields.divb_err = {0.1, 0.2, 1e9};
  const auto d = compute_diagnostics(layout, physics, y, masses, fields);
  CHECK(d.divb_err_mean == doctest::Approx(0.1).epsilon(1e-15));
  CHECK(d.divb_err_max == 0.2);
}

namespace {

// Two processes of a distributed run played by two threads: each call hands this
// thread's values to the other and combines both (in place), as MpiDistribution does.
struct TwoParts {
  std::barrier<> sync{2};
  std::vector<double> slot[2];
};
class TwoThreadReduction final : public DiagnosticsReduction {
 public:
  TwoThreadReduction(TwoParts& parts, int me) : parts_(parts), me_(me) {}
  void max_over_ranks(std::span<double> values) const override { combine(values, true); }
  void sum_over_ranks(std::span<double> values) const override { combine(values, false); }

 private:
  void combine(std::span<double> values, bool max) const {
    parts_.slot[me_].assign(values.begin(), values.end());
    parts_.sync.arrive_and_wait();
    for (std::size_t i = 0; i < values.size(); ++i)
      values[i] = max ? std::max(parts_.slot[0][i], parts_.slot[1][i]) : parts_.slot[0][i] + parts_.slot[1][i];
    parts_.sync.arrive_and_wait();  // both have read the slots before either writes again
  }
  TwoParts& parts_;
  int me_;
};

// Particles with |B| along x, |v| along y, h|div B|/|B| and masses as given (B form, rho = 1).
struct Particles {
  StateLayout layout;
  std::vector<double> y, masses;
  ParticleFields fields;
};
Particles particles(const std::vector<double>& bx, const std::vector<double>& vy, const std::vector<double>& ratio,
                    const std::vector<double>& masses) {
  Particles p{StateLayout{1, bx.size(), false}, {}, masses, {}};
  p.y.assign(p.layout.size(), 0.0);
  for (std::size_t a = 0; a < bx.size(); ++a) {
    p.y[p.layout.offset(Block::magnetic) + 3 * a] = bx[a];
    p.y[p.layout.offset(Block::velocity) + 3 * a + 1] = vy[a];
  }
  p.fields.rho.assign(bx.size(), 1.0);
  p.fields.divb_err = ratio;
  return p;
}

}  // namespace

TEST_CASE("diagnostics: reduced over two processes, those of all their particles") {
  // The three particles of the test above split 1 + 2 among two processes: the floor must
  // come from the largest |B| of all (the second process alone holds only 1e-9 and 1e-11
  // and would count the 1e-11 particle's 1e9), the mean divide by all three particles,
  // and the rms of v_y (v_y = 1, 2, 3) run over all of them. Sums of a few exact terms:
  // equal to round-off (1e-15 relative) to the serial answer.
  PhysicsOptions physics;
  physics.induction = Induction::b;
  const Particles whole = particles({1.0, 1e-9, 1e-11}, {1.0, 2.0, 3.0}, {0.1, 0.2, 1e9}, {1.0, 2.0, 3.0});
  const Particles part[2] = {particles({1.0}, {1.0}, {0.1}, {1.0}),
                             particles({1e-9, 1e-11}, {2.0, 3.0}, {0.2, 1e9}, {2.0, 3.0})};
  const GlobalDiagnostics serial = compute_diagnostics(whole.layout, physics, whole.y, whole.masses, whole.fields);
  TwoParts parts;
  GlobalDiagnostics reduced[2];
  auto run = [&](int r) {
    const TwoThreadReduction over(parts, r);
    reduced[r] = compute_diagnostics(part[r].layout, physics, part[r].y, part[r].masses, part[r].fields, &over);
  };
  std::thread other(run, 1);
  run(0);
  other.join();
  for (const GlobalDiagnostics& d : reduced) {
    CHECK(d.divb_err_mean == doctest::Approx(0.1).epsilon(1e-15));
    CHECK(d.divb_err_max == 0.2);
    CHECK(d.kinetic == doctest::Approx(serial.kinetic).epsilon(1e-15));  // (1 + 8 + 27) / 2
    CHECK(d.magnetic == doctest::Approx(serial.magnetic).epsilon(1e-15));
    CHECK(d.momentum[1] == doctest::Approx(serial.momentum[1]).epsilon(1e-15));  // 1 + 4 + 9
    CHECK(d.vrms[1] == doctest::Approx(std::sqrt(14.0 / 3.0)).epsilon(1e-15));
    CHECK(d.vmax == 3.0);
  }
}
