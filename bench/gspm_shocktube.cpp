// Shock-tube convergence of GSPM (or SPM) against the 1D grid reference (docs/gspm.md §7):
//   (from the repository root) gspm_shocktube --case rj1a [--n 200,400,800] [--cells 3200] [--scheme gspm|spm]
//                  [--hydro] [--profile PREFIX] [--set key=value]... [GSPM variant flags]
// Variant flags (GspmOptions, docs/gspm.md): --induction published|consistent|split|
// split_conservative|split_conjugate|split_conjugate_flux (default: GspmInduction::automatic),
// --limiter minmod3,
// --no-shock-switch, --no-force-omega, --low-beta-blend, --force-kernel sqrt2_h,
// --entropy-fallback.
// --hydro sets B = 0 in the case and in the reference. For each n it prints the L1 errors
// (1/L) sum |q - q_ref| m/rho of rho, v_x, B_y on [-0.5, 0.5], the total-energy change, and
// every plateau of the reference rho, B_y and P (runs of cells within 1e-4 relative of each
// other, at least 0.03 long) with the median of the particle values in its central half,
// and how many particles lie in that half. --profile PREFIX writes every particle at t_end
// to PREFIX_n<N>.csv (x, rho, vx, vy, bx, by, p).
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <exception>
#include <iostream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "spmode/analysis/grid_mhd.hpp"
#include "spmode/integrators/integrators.hpp"
#include "spmode/io/case.hpp"
#include "spmode/run/diagnostics.hpp"
#include "spmode/schemes/gspm/gspm.hpp"
#include "spmode/schemes/spm/spm.hpp"
#include "spmode/setup/scene.hpp"

using namespace spmode;

namespace {

struct Args {
  std::string name = "rj1a", scheme = "gspm";
  std::vector<int> n{200, 400, 800};
  int cells = 3200;
  bool hydro = false;
  std::string profile;
  std::vector<std::string> overrides;
  GspmOptions gspm;
};

std::vector<int> parse_list(const std::string& s) {
  std::vector<int> out;
  std::stringstream ss(s);
  for (std::string item; std::getline(ss, item, ',');) out.push_back(std::stoi(item));
  return out;
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) throw std::invalid_argument("missing value after " + s);
      return argv[++i];
    };
    if (s == "--case") a.name = value();
    else if (s == "--n") a.n = parse_list(value());
    else if (s == "--cells") a.cells = std::stoi(value());
    else if (s == "--scheme") a.scheme = value();
    else if (s == "--hydro") a.hydro = true;
    else if (s == "--profile") a.profile = value();
    else if (s == "--set") a.overrides.push_back(value());
    else if (s == "--induction") {
      const std::string v = value();
      if (v == "consistent") a.gspm.induction = GspmInduction::consistent;
      else if (v == "split") a.gspm.induction = GspmInduction::split;
      else if (v == "split_conservative") a.gspm.induction = GspmInduction::split_conservative;
      else if (v == "split_conjugate") a.gspm.induction = GspmInduction::split_conjugate;
      else if (v == "split_conjugate_flux") a.gspm.induction = GspmInduction::split_conjugate_flux;
      else if (v == "published") a.gspm.induction = GspmInduction::published;
      else throw std::invalid_argument(
          "--induction must be published, consistent, split, split_conservative, split_conjugate or "
          "split_conjugate_flux");
    }
    else if (s == "--limiter" && value() == "minmod3") a.gspm.limiter = GspmLimiter::minmod3;
    else if (s == "--no-shock-switch") a.gspm.shock_switch = false;
    else if (s == "--no-force-omega") a.gspm.force_omega = false;
    else if (s == "--low-beta-blend") a.gspm.low_beta_blend = true;
    else if (s == "--entropy-fallback") a.gspm.entropy_fallback = true;
    else if (s == "--force-kernel" && value() == "sqrt2_h") a.gspm.force_kernel = GspmForceKernel::sqrt2_h;
    else throw std::invalid_argument("unknown or bad argument '" + s + "' (see the header of bench/gspm_shocktube.cpp)");
  }
  if (a.scheme != "gspm" && a.scheme != "spm") throw std::invalid_argument("--scheme must be gspm or spm");
  return a;
}

// The reference at xa: linear between the uniform grid's cell centres, constant beyond.
double interp(const std::vector<double>& x, const std::vector<double>& q, double xa) {
  const double pos = std::clamp((xa - x.front()) / (x[1] - x[0]), 0.0, static_cast<double>(x.size() - 1));
  const std::size_t i = std::min(static_cast<std::size_t>(pos), x.size() - 2);
  return q[i] + (pos - static_cast<double>(i)) * (q[i + 1] - q[i]);
}

struct Profile {
  std::vector<double> x, rho, vx, vy, bx, by, p, m;
  double energy = 0;  // E(t_end)/E(0) - 1
};

// The plateaus of the reference q: [x0, x1, value].
std::vector<std::array<double, 3>> plateaus(const std::vector<double>& x, const std::vector<double>& q) {
  std::vector<std::array<double, 3>> out;
  std::size_t start = 0;
  for (std::size_t i = 1; i <= x.size(); ++i) {
    const bool breaks = i == x.size() || std::abs(q[i] - q[start]) > 1e-4 * std::abs(q[start]);
    if (!breaks) continue;
    if (x[i - 1] - x[start] >= 0.03 && x[start] > -0.5 && x[i - 1] < 0.5)
      out.push_back({x[start], x[i - 1], q[(start + i - 1) / 2]});
    start = i;
  }
  return out;
}

// The median of q over the particles in (x0, x1), and their number.
std::pair<double, std::size_t> median_in(const Profile& s, const std::vector<double>& q, double x0, double x1) {
  std::vector<double> v;
  for (std::size_t a = 0; a < s.x.size(); ++a)
    if (s.x[a] > x0 && s.x[a] < x1) v.push_back(q[a]);
  if (v.empty()) return {NAN, 0};
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return {v[v.size() / 2], v.size()};
}

void write_profile(const Profile& s, const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "w");
  if (f == nullptr) throw std::runtime_error("cannot write " + path);
  std::fprintf(f, "x,rho,vx,vy,bx,by,p\n");
  for (std::size_t a = 0; a < s.x.size(); ++a)
    std::fprintf(f, "%.10g,%.10g,%.10g,%.10g,%.10g,%.10g,%.10g\n", s.x[a], s.rho[a], s.vx[a], s.vy[a], s.bx[a], s.by[a], s.p[a]);
  if (std::fclose(f) != 0) throw std::runtime_error("cannot write " + path);
}

Profile run(const Args& args, int n) {
  std::vector<std::string> ov = args.overrides;
  ov.push_back("scene.n=" + std::to_string(n));
  if (args.hydro) {
    ov.push_back("scene.shock_tube.left.B=[0.0, 0.0, 0.0]");
    ov.push_back("scene.shock_tube.right.B=[0.0, 0.0, 0.0]");
  }
  CaseConfig config = load_case("cases/" + args.name + ".toml", ov);
  const bool gspm = args.scheme == "gspm";
  config.physics.scheme = Scheme::spm;  // the scene's density pass (the same W(h) summation)
  Scene scene = build_scene(config);
  scene.setup.physics.scheme = gspm ? Scheme::gspm : Scheme::spm;
  std::unique_ptr<RightHandSide> rhs;
  if (gspm) rhs = make_gspm(scene.setup, args.gspm);
  else rhs = make_spm(scene.setup);
  std::vector<double> y = scene.y0, f(y.size());
  if (rhs->evaluate(0.0, y.data(), f.data()) != 0) throw std::runtime_error(rhs->last_error());
  const StateLayout& L = scene.layout;
  const double e0 = compute_diagnostics(L, scene.setup.physics, y, rhs->masses(), rhs->fields()).total();
  double t = 0.0;
  auto integrator = make_integrator(config.integrator, *rhs, 0.0, y);
  integrator->advance_to(config.scene.t_end, y, t);
  if (rhs->evaluate(t, y.data(), f.data()) != 0) throw std::runtime_error(rhs->last_error());
  const auto& fl = rhs->fields();
  Profile s;
  for (std::size_t a = 0; a < L.n; ++a) {
    s.x.push_back(y[a]);
    s.rho.push_back(fl.rho[a]);
    s.vx.push_back(y[L.offset(Block::velocity) + 3 * a]);
    s.vy.push_back(y[L.offset(Block::velocity) + 3 * a + 1]);
    s.bx.push_back(y[L.offset(Block::magnetic) + 3 * a] * fl.rho[a]);
    s.by.push_back(y[L.offset(Block::magnetic) + 3 * a + 1] * fl.rho[a]);
    s.p.push_back(fl.pressure[a]);
    s.m.push_back(rhs->masses()[a]);
  }
  s.energy = compute_diagnostics(L, scene.setup.physics, y, rhs->masses(), fl).total() / e0 - 1.0;
  return s;
}

void report(const Profile& s, const GridState& ref) {
  double l1[3] = {0, 0, 0};
  for (std::size_t a = 0; a < s.x.size(); ++a) {
    if (s.x[a] < -0.5 || s.x[a] > 0.5) continue;
    const double w = s.m[a] / s.rho[a];
    l1[0] += w * std::abs(s.rho[a] - interp(ref.x, ref.rho, s.x[a]));
    l1[1] += w * std::abs(s.vx[a] - interp(ref.x, ref.vx, s.x[a]));
    l1[2] += w * std::abs(s.by[a] - interp(ref.x, ref.by, s.x[a]));
  }
  std::printf("  L1 rho %.4g  vx %.4g  By %.4g  dE/E %.3g\n", l1[0], l1[1], l1[2], s.energy);
  auto show = [&](const char* what, const std::vector<double>& r, const std::vector<double>& q) {
    for (const auto& pl : plateaus(ref.x, r)) {
      const double w = 0.25 * (pl[1] - pl[0]);
      const auto [got, count] = median_in(s, q, pl[0] + w, pl[1] - w);
      std::printf("  plateau %-3s [%+.3f, %+.3f]  ref %.4f  got %.4f  (%+.2f %%)  %zu particles\n", what, pl[0], pl[1],
                  pl[2], got, 100.0 * (got / pl[2] - 1.0), count);
    }
  };
  show("rho", ref.rho, s.rho);
  show("By", ref.by, s.by);
  show("P", ref.p, s.p);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    const Args args = parse(argc, argv);
    GridProblem g = standard_shock_tube(args.name);
    if (args.hydro) {
      g.setup.left.by = g.setup.left.bz = g.setup.right.by = g.setup.right.bz = 0.0;
      g.bx = 0.0;
    }
    const GridState ref = solve_shock_tube_grid(g.setup, args.cells, g.t_end, g.isothermal, g.gamma_or_cs, g.bx);
    for (int n : args.n) {
      std::printf("%s %s%s n = %d (reference %d cells)\n", args.name.c_str(), args.scheme.c_str(),
                  args.hydro ? " hydro" : "", n, args.cells);
      std::fflush(stdout);
      try {
        const Profile s = run(args, n);
        report(s, ref);
        if (!args.profile.empty()) write_profile(s, args.profile + "_n" + std::to_string(n) + ".csv");
      } catch (const std::exception& e) {
        std::printf("  FAILED: %s\n", e.what());
      }
      std::fflush(stdout);
    }
  } catch (const std::exception& e) {
    std::cerr << "gspm_shocktube: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
