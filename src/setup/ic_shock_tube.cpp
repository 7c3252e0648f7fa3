// ic = "shock_tube": two uniform states meeting at x = x0, with equal masses and the
// spacing of each side set by its density (initial_condition.hpp).
#include <algorithm>
#include <cmath>

#include "setup/initial_condition.hpp"

namespace spmode {

namespace {

using casetext::fmt_bound;
using casetext::fmt_double;

template <bool Left>
ShockState& side(CaseConfig& c) {
  return Left ? c.scene.shock_tube.left : c.scene.shock_tube.right;
}

// rho; with the isothermal EOS its pressure cs^2 rho, which the resolved case writes as p.
template <bool Left>
schema::Key rho_key() {
  schema::Key k =
      schema::number("rho", kPositive, +[](CaseConfig& c) -> double& { return side<Left>(c).rho; },
                     {.meaning = "density", .used_by = "ic = shock_tube"});
  return schema::then(std::move(k), [](Section& s, CaseConfig& c) {
    if (c.physics.eos != EosKind::isothermal) return;
    const double p_iso = c.physics.cs * c.physics.cs * side<Left>(c).rho;
    // The resolved case writes p, so it must read back (and the scheme needs it > 0).
    if (!(p_iso > 0.0 && std::isfinite(p_iso)))
      s.fail("rho", "gives the isothermal pressure cs^2 rho = " + fmt_double(p_iso) +
                        ", which is not a positive finite number");
  });
}

template <bool Left>
schema::Key p_key() {
  schema::Key k =
      schema::number("p", kPositive, +[](CaseConfig& c) -> double& { return side<Left>(c).p; },
                     {.meaning = "pressure (isothermal: cs²·rho, may be left out; a given "
                                 "value must equal it)",
                      .used_by = "ic = shock_tube"});
  k.read = [](Section& s, CaseConfig& c) {
    ShockState& state = side<Left>(c);
    if (c.physics.eos == EosKind::isothermal) {
      const double p_iso = c.physics.cs * c.physics.cs * state.rho;
      if (auto p = s.opt_number("p", kPositive)) {
        if (std::abs(*p - p_iso) > 1e-12 * p_iso)
          s.fail("p", "must equal cs^2 rho = " + fmt_bound(p_iso) +
                          " for the isothermal EOS (or be left out)");
      }
      state.p = p_iso;
    } else {
      state.p = s.number("p", state.p, kPositive);
    }
  };
  return k;
}

template <bool Left>
const schema::Table& state_table() {
  static const schema::Table table{
      Left ? "scene.shock_tube.left" : "scene.shock_tube.right",
      Left ? "(the state at x < x0)" : "(the state at x > x0)",
      {rho_key<Left>(), p_key<Left>(),
       schema::vector3("v",
                       +[](CaseConfig& c) -> std::array<double, 3>& { return side<Left>(c).v; },
                       {.meaning = "velocity", .used_by = "ic = shock_tube"}),
       schema::vector3(
           "B", +[](CaseConfig& c) -> std::array<double, 3>& { return side<Left>(c).B; },
           {.meaning = "magnetic field in `physics.units`", .used_by = "ic = shock_tube"})},
      nullptr};
  return table;
}

schema::Key x0_key() {
  schema::Key k;
  k.name = "x0";
  k.doc = {.meaning = "interface position",
           .allowed = "inside the box, open interval",
           .fallback = "box centre in x",
           .type = "number",
           .used_by = "ic = shock_tube"};
  k.read = [](Section& s, CaseConfig& c) {
    const SceneConfig& sc = c.scene;
    ShockTubeConfig& st = c.scene.shock_tube;
    st.x0 = 0.5 * (sc.box_min[0] + sc.box_max[0]);
    st.x0 = s.number("x0", st.x0, {sc.box_min[0], sc.box_max[0], true, true});
  };
  k.value = [](const CaseConfig& c) { return fmt_double(c.scene.shock_tube.x0); };
  return k;
}

schema::Table table() {
  return {"scene.shock_tube",
          "(ic = \"shock_tube\")",
          {x0_key(),
           schema::table_key("left", state_table<true>(),
                             {.meaning = "state at x < x0",
                              .allowed = "see below",
                              .fallback = "`{rho = 1, p = 1}`",
                              .used_by = "ic = shock_tube"}),
           schema::table_key("right", state_table<false>(),
                             {.meaning = "state at x > x0",
                              .allowed = "see below",
                              .fallback = "`{rho = 0.125, p = 0.1}`",
                              .used_by = "ic = shock_tube"})},
          nullptr};
}

// 1D two-state tube along x with equal masses: n particles on the left of x0, the right
// spacing set by rho_L dx_L = rho_R dx_R. Other dimensions get the left spacing; h from the
// local spacing, hfact (m / rho_side)^(1/d).
void place(SceneDraft& d) {
  SceneConfig& scene = d.scene;
  const auto& st = scene.shock_tube;
  if (st.x0 <= scene.box_min[0] || st.x0 >= scene.box_max[0])
    throw CaseError("scene.shock_tube.x0 = " + std::to_string(st.x0) +
                    ": must lie inside the box along x");
  const double dx_left = (st.x0 - scene.box_min[0]) / scene.n;
  const double dx_right = dx_left * st.left.rho / st.right.rho;
  std::vector<double> xs;
  for (double x = scene.box_min[0] + 0.5 * dx_left; x < st.x0; x += dx_left) xs.push_back(x);
  for (double x = st.x0 + 0.5 * dx_right; x < scene.box_max[0]; x += dx_right) xs.push_back(x);
  std::array<int, 3> counts{static_cast<int>(xs.size()), 1, 1};
  for (int k = 1; k < scene.dim; ++k)
    counts[k] = std::max(1, static_cast<int>(std::lround(scene.length(k) / dx_left)));
  scene.counts = counts;
  scene.dx = dx_left;
  double cross = 1.0;
  for (int k = 1; k < scene.dim; ++k) cross *= scene.length(k) / counts[k];
  d.mass = st.left.rho * dx_left * cross;
  d.x.clear();
  for (int k = 0; k < counts[2]; ++k)
    for (int j = 0; j < counts[1]; ++j)
      for (double xi : xs) {
        d.x.push_back(xi);
        if (scene.dim > 1)
          d.x.push_back(scene.box_min[1] + scene.length(1) / counts[1] * (j + 0.5));
        if (scene.dim > 2)
          d.x.push_back(scene.box_min[2] + scene.length(2) / counts[2] * (k + 0.5));
      }
  d.dx = scene.dx;
  d.normalise_density = false;
  const double hfact = d.config.physics.hfact;
  d.h0.assign(d.count(), 0.0);
  for (std::size_t a = 0; a < d.count(); ++a) {
    const double rho = d.x[a * d.dim] < st.x0 ? st.left.rho : st.right.rho;
    d.h0[a] = hfact * std::pow(d.mass / rho, 1.0 / d.dim);
  }
}

const ShockState& state_at(const SceneDraft& d, std::size_t a) {
  const auto& st = d.scene.shock_tube;
  return d.x[a * d.dim] < st.x0 ? st.left : st.right;
}

// The states' velocities and fields (B as written, in physics.units; the background field
// of [physics] is not used).
void perturb(SceneDraft& d) {
  const double to_code = d.config.field_to_code();
  for (std::size_t a = 0; a < d.count(); ++a) {
    const ShockState& s = state_at(d, a);
    for (int c = 0; c < 3; ++c) {
      d.v[3 * a + c] = s.v[c];
      d.b[3 * a + c] = s.B[c] * to_code;
    }
  }
}

double energy(const SceneDraft& d, std::size_t a, double) {
  const ShockState& s = state_at(d, a);
  const double gm1 = d.config.physics.gamma - 1.0;
  return s.p / (gm1 * s.rho);
}

void scales(const CaseConfig& c, double cf, double& v_pert, double& b_scale) {
  v_pert = cf;
  for (const ShockState* s : {&c.scene.shock_tube.left, &c.scene.shock_tube.right})
    b_scale = std::max(b_scale, std::hypot(s->B[0], s->B[1], s->B[2]) * c.field_to_code());
}

// As place() lays them: n on the left of x0; the right spacing from rho_L dx_L = rho_R dx_R.
double particle_count(const SceneConfig& s) {
  const auto& st = s.shock_tube;
  const double dx_left = (st.x0 - s.box_min[0]) / s.n;
  const double dx_right = dx_left * st.left.rho / st.right.rho;
  double count = s.n + (s.box_max[0] - st.x0) / dx_right + 1;
  for (int d = 1; d < s.dim; ++d) count *= std::max(1.0, std::round(s.length(d) / dx_left));
  return count;
}

}  // namespace

const InitialConditionType& ic_shock_tube() {
  static const InitialConditionType type{.name = "shock_tube",
                                         .table = table(),
                                         .place = place,
                                         .perturb = perturb,
                                         .energy = energy,
                                         .scales = scales,
                                         .particle_count = particle_count};
  return type;
}

}  // namespace spmode
