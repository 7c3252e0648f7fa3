// 1D finite-volume ideal MHD reference solver (include/spmode/analysis/grid_mhd.hpp).
#include "spmode/analysis/grid_mhd.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <stdexcept>
#include <string>

namespace spmode {

namespace {

// Component order of both the conservative U and the primitive W arrays.
enum : int { RHO = 0, MX, MY, MZ, BY, BZ, EN, NVAR };  // W: rho, vx, vy, vz, By, Bz, p
using Vec = std::array<double, NVAR>;

struct Eos {
  bool isothermal;
  double gamma;  // adiabatic index
  double cs;     // isothermal sound speed
  double bx;
};

double sgn(double x) { return (x > 0.0) - (x < 0.0); }

double pressure_of(const Eos& eos, const Vec& w) { return eos.isothermal ? eos.cs * eos.cs * w[RHO] : w[EN]; }

Vec to_conservative(const Eos& eos, const Vec& w) {
  Vec u{};
  u[RHO] = w[RHO];
  u[MX] = w[RHO] * w[MX];
  u[MY] = w[RHO] * w[MY];
  u[MZ] = w[RHO] * w[MZ];
  u[BY] = w[BY];
  u[BZ] = w[BZ];
  const double v2 = w[MX] * w[MX] + w[MY] * w[MY] + w[MZ] * w[MZ];
  const double b2 = eos.bx * eos.bx + w[BY] * w[BY] + w[BZ] * w[BZ];
  u[EN] = eos.isothermal ? 0.0 : w[EN] / (eos.gamma - 1.0) + 0.5 * w[RHO] * v2 + 0.5 * b2;
  return u;
}

Vec to_primitive(const Eos& eos, const Vec& u) {
  Vec w{};
  w[RHO] = u[RHO];
  w[MX] = u[MX] / u[RHO];
  w[MY] = u[MY] / u[RHO];
  w[MZ] = u[MZ] / u[RHO];
  w[BY] = u[BY];
  w[BZ] = u[BZ];
  const double v2 = w[MX] * w[MX] + w[MY] * w[MY] + w[MZ] * w[MZ];
  const double b2 = eos.bx * eos.bx + w[BY] * w[BY] + w[BZ] * w[BZ];
  w[EN] = eos.isothermal ? eos.cs * eos.cs * u[RHO]
                         : (eos.gamma - 1.0) * (u[EN] - 0.5 * u[RHO] * v2 - 0.5 * b2);
  return w;
}

// Fast magnetosonic speed along x: c_f^2 = [a^2 + b^2 + sqrt((a^2 + b^2)^2 - 4 a^2 bx^2/rho)]/2.
double fast_speed(const Eos& eos, const Vec& w) {
  const double a2 = eos.isothermal ? eos.cs * eos.cs : eos.gamma * w[EN] / w[RHO];
  const double b2 = (eos.bx * eos.bx + w[BY] * w[BY] + w[BZ] * w[BZ]) / w[RHO];
  const double bx2 = eos.bx * eos.bx / w[RHO];
  const double s = a2 + b2;
  return std::sqrt(0.5 * (s + std::sqrt(std::max(s * s - 4.0 * a2 * bx2, 0.0))));
}

// Physical flux along x of the conservative variables.
Vec physical_flux(const Eos& eos, const Vec& w, const Vec& u) {
  const double bx = eos.bx;
  const double pt = pressure_of(eos, w) + 0.5 * (bx * bx + w[BY] * w[BY] + w[BZ] * w[BZ]);
  const double vb = w[MX] * bx + w[MY] * w[BY] + w[MZ] * w[BZ];
  Vec f{};
  f[RHO] = u[MX];
  f[MX] = u[MX] * w[MX] + pt - bx * bx;
  f[MY] = u[MY] * w[MX] - bx * w[BY];
  f[MZ] = u[MZ] * w[MX] - bx * w[BZ];
  f[BY] = w[BY] * w[MX] - bx * w[MY];
  f[BZ] = w[BZ] * w[MX] - bx * w[MZ];
  f[EN] = eos.isothermal ? 0.0 : (u[EN] + pt) * w[MX] - bx * vb;
  return f;
}

// Transverse part of an outer (*) HLLD state across the fast wave S from the state w,
// given rho* and S_M (general form valid for both the adiabatic and isothermal HLLD,
// solved from the jump conditions of B_t and rho v_t across S; with
// rho*(S - S_M) = rho (S - u) it is Miyoshi & Kusano eqs. (44)-(47)).
void outer_transverse(const Eos& eos, const Vec& w, double S, double SM, double rhos,
                      double& vys, double& vzs, double& bys, double& bzs) {
  const double bx = eos.bx;
  const double den = rhos * (S - SM) * (S - SM) - bx * bx;
  const double su = S - w[MX];
  if (std::abs(den) <= 1e-12 * (rhos * (S - SM) * (S - SM) + bx * bx)) {
    // Degenerate (S = S_M +- |B_x|/sqrt(rho*)): no transverse jump (Miyoshi & Kusano §4).
    vys = w[MY]; vzs = w[MZ]; bys = w[BY]; bzs = w[BZ];
    return;
  }
  const double a = w[RHO] * su * (S - SM) - bx * bx;
  vys = (w[MY] * a - bx * w[BY] * (SM - w[MX])) / den;
  vzs = (w[MZ] * a - bx * w[BZ] * (SM - w[MX])) / den;
  bys = (w[BY] * su + bx * (w[MY] - vys)) / (S - SM);
  bzs = (w[BZ] * su + bx * (w[MZ] - vzs)) / (S - SM);
}

Vec hlld_flux(const Eos& eos, const Vec& wl, const Vec& wr) {
  const double bx = eos.bx;
  const Vec ul = to_conservative(eos, wl), ur = to_conservative(eos, wr);
  const Vec fl = physical_flux(eos, wl, ul), fr = physical_flux(eos, wr, ur);
  const double cf = std::max(fast_speed(eos, wl), fast_speed(eos, wr));
  const double SL = std::min(wl[MX], wr[MX]) - cf;  // Miyoshi & Kusano eq. (67)
  const double SR = std::max(wl[MX], wr[MX]) + cf;
  if (SL >= 0.0) return fl;
  if (SR <= 0.0) return fr;

  const double ptl = pressure_of(eos, wl) + 0.5 * (bx * bx + wl[BY] * wl[BY] + wl[BZ] * wl[BZ]);
  const double ptr = pressure_of(eos, wr) + 0.5 * (bx * bx + wr[BY] * wr[BY] + wr[BZ] * wr[BZ]);
  double SM, rhosl, rhosr, pts = 0.0;
  if (eos.isothermal) {
    // Mignone (2007): rho* and (rho u)* are the HLL averages, S_M = (rho u)^hll / rho^hll.
    const double rho_hll = (SR * ur[RHO] - SL * ul[RHO] - fr[RHO] + fl[RHO]) / (SR - SL);
    const double m_hll = (SR * ur[MX] - SL * ul[MX] - fr[MX] + fl[MX]) / (SR - SL);
    SM = m_hll / rho_hll;
    rhosl = rhosr = rho_hll;
  } else {
    const double dl = (SL - wl[MX]) * wl[RHO], dr = (SR - wr[MX]) * wr[RHO];
    SM = (dr * wr[MX] - dl * wl[MX] - ptr + ptl) / (dr - dl);                       // eq. (38)
    pts = (dr * ptl - dl * ptr + dl * dr * (wr[MX] - wl[MX])) / (dr - dl);           // eq. (41)
    rhosl = dl / (SL - SM);                                                          // eq. (43)
    rhosr = dr / (SR - SM);
  }

  // Outer states U*_L, U*_R.
  auto outer = [&](const Vec& w, const Vec& u, double S, double rhos, double pt) {
    double vy, vz, by, bz;
    outer_transverse(eos, w, S, SM, rhos, vy, vz, by, bz);
    Vec us{};
    us[RHO] = rhos;
    us[MX] = rhos * SM;
    us[MY] = rhos * vy;
    us[MZ] = rhos * vz;
    us[BY] = by;
    us[BZ] = bz;
    if (!eos.isothermal) {
      const double vb = w[MX] * bx + w[MY] * w[BY] + w[MZ] * w[BZ];
      const double vbs = SM * bx + vy * by + vz * bz;
      us[EN] = ((S - w[MX]) * u[EN] - pt * w[MX] + pts * SM + bx * (vb - vbs)) / (S - SM);  // eq. (48)
    }
    return us;
  };
  const Vec usl = outer(wl, ul, SL, rhosl, ptl);
  const Vec usr = outer(wr, ur, SR, rhosr, ptr);

  Vec fsl{}, fsr{};
  for (int k = 0; k < NVAR; ++k) {
    fsl[k] = fl[k] + SL * (usl[k] - ul[k]);
    fsr[k] = fr[k] + SR * (usr[k] - ur[k]);
  }
  const double sql = std::sqrt(rhosl), sqr = std::sqrt(rhosr);
  const double SsL = SM - std::abs(bx) / sql, SsR = SM + std::abs(bx) / sqr;  // eq. (51)
  if (SsL >= 0.0) return fsl;
  if (SsR <= 0.0) return fsr;

  // Central (**) states across the rotational discontinuities, eqs. (59)-(63).
  const double s = sgn(bx);
  const double vyl = usl[MY] / rhosl, vzl = usl[MZ] / rhosl;
  const double vyr = usr[MY] / rhosr, vzr = usr[MZ] / rhosr;
  const double inv = 1.0 / (sql + sqr);
  const double vyss = (sql * vyl + sqr * vyr + (usr[BY] - usl[BY]) * s) * inv;
  const double vzss = (sql * vzl + sqr * vzr + (usr[BZ] - usl[BZ]) * s) * inv;
  const double byss = (sql * usr[BY] + sqr * usl[BY] + sql * sqr * (vyr - vyl) * s) * inv;
  const double bzss = (sql * usr[BZ] + sqr * usl[BZ] + sql * sqr * (vzr - vzl) * s) * inv;
  const double vbss = SM * bx + vyss * byss + vzss * bzss;
  auto central = [&](const Vec& us, double rhos, double sq, double side_sign) {
    Vec uss = us;
    uss[MY] = rhos * vyss;
    uss[MZ] = rhos * vzss;
    uss[BY] = byss;
    uss[BZ] = bzss;
    if (!eos.isothermal) {
      const double vbs = SM * bx + (us[MY] * us[BY] + us[MZ] * us[BZ]) / rhos;
      uss[EN] = us[EN] + side_sign * sq * (vbs - vbss) * s;  // eq. (63): - for L, + for R
    }
    return uss;
  };
  Vec f{};
  if (SM >= 0.0) {
    const Vec ussl = central(usl, rhosl, sql, -1.0);
    for (int k = 0; k < NVAR; ++k) f[k] = fsl[k] + SsL * (ussl[k] - usl[k]);
  } else {
    const Vec ussr = central(usr, rhosr, sqr, +1.0);
    for (int k = 0; k < NVAR; ++k) f[k] = fsr[k] + SsR * (ussr[k] - usr[k]);
  }
  return f;
}

double limited(GridLimiter lim, double dm, double dp) {
  if (dm * dp <= 0.0) return 0.0;
  const double s = sgn(dm);
  const double a = std::abs(dm), b = std::abs(dp);
  if (lim == GridLimiter::minmod) return s * std::min(a, b);
  return s * std::min({2.0 * a, 2.0 * b, 0.5 * (a + b)});  // monotonised central
}

void require(bool ok, const std::string& what) {
  if (!ok) throw std::invalid_argument("solve_shock_tube_grid: " + what);
}

}  // namespace

GridState evolve_grid_mhd(const GridShockTube& setup, const GridState& initial, double t_end,
                          bool isothermal, double gamma_or_cs, double bx) {
  const int n = static_cast<int>(initial.x.size());
  require(n >= 4, "need at least 4 cells, got " + std::to_string(n));
  require(setup.xmax > setup.xmin, "xmax must exceed xmin");
  require(setup.cfl > 0.0 && setup.cfl <= 0.8, "cfl must be in (0, 0.8], got " + std::to_string(setup.cfl));
  require(t_end >= 0.0 && std::isfinite(t_end), "t_end must be >= 0, got " + std::to_string(t_end));
  require(std::isfinite(bx), "bx must be finite");
  if (isothermal) require(gamma_or_cs > 0.0, "cs must be > 0, got " + std::to_string(gamma_or_cs));
  else require(gamma_or_cs > 1.0, "gamma must be > 1, got " + std::to_string(gamma_or_cs));
  const Eos eos{isothermal, isothermal ? 0.0 : gamma_or_cs, isothermal ? gamma_or_cs : 0.0, bx};
  const double dx = (setup.xmax - setup.xmin) / n;

  constexpr int ng = 2;  // ghost cells per side
  std::vector<Vec> u(n + 2 * ng);
  for (int i = 0; i < n; ++i) {
    const Vec w{initial.rho[i], initial.vx[i], initial.vy[i], initial.vz[i],
                initial.by[i],  initial.bz[i], initial.p[i]};
    require(w[RHO] > 0.0, "density must be > 0 at cell " + std::to_string(i));
    require(isothermal || w[EN] > 0.0, "pressure must be > 0 at cell " + std::to_string(i));
    u[i + ng] = to_conservative(eos, w);
  }

  std::vector<Vec> w(n + 2 * ng), flux(n + 1), rhs(n);
  auto fill_ghosts = [&](std::vector<Vec>& a) {
    for (int g = 0; g < ng; ++g) {
      if (setup.boundary == GridBoundary::periodic) {
        a[g] = a[n + g];
        a[n + ng + g] = a[ng + g];
      } else {
        a[g] = a[ng];
        a[n + ng + g] = a[n + ng - 1];
      }
    }
  };
  // du/dt = -(F_{i+1/2} - F_{i-1/2})/dx from the current u (ghosts filled inside).
  auto compute_rhs = [&](std::vector<Vec>& state) {
    fill_ghosts(state);
    for (int i = 0; i < n + 2 * ng; ++i) w[i] = to_primitive(eos, state[i]);
    for (int f = 0; f <= n; ++f) {
      const int il = f + ng - 1, ir = f + ng;  // cells left and right of face f
      Vec wl = w[il], wr = w[ir];
      if (setup.second_order) {
        Vec tl{}, tr{};
        for (int k = 0; k < NVAR; ++k) {
          tl[k] = w[il][k] + 0.5 * limited(setup.limiter, w[il][k] - w[il - 1][k], w[ir][k] - w[il][k]);
          tr[k] = w[ir][k] - 0.5 * limited(setup.limiter, w[ir][k] - w[il][k], w[ir + 1][k] - w[ir][k]);
        }
        // Positivity fallback: first order at this face if a reconstructed rho or p fails.
        const bool ok = tl[RHO] > 0.0 && tr[RHO] > 0.0 && (isothermal || (tl[EN] > 0.0 && tr[EN] > 0.0));
        if (ok) { wl = tl; wr = tr; }
      }
      flux[f] = hlld_flux(eos, wl, wr);
    }
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < NVAR; ++k) rhs[i][k] = -(flux[i + 1][k] - flux[i][k]) / dx;
  };

  double t = 0.0;
  std::vector<Vec> u1(u.size());
  long steps = 0;
  while (t < t_end) {
    fill_ghosts(u);
    double smax = 0.0;
    for (int i = ng; i < n + ng; ++i) {
      const Vec wi = to_primitive(eos, u[i]);
      if (!(wi[RHO] > 0.0) || (!isothermal && !(wi[EN] > 0.0)))
        throw std::runtime_error("solve_shock_tube_grid: non-positive density or pressure at cell " +
                                 std::to_string(i - ng) + ", t = " + std::to_string(t));
      smax = std::max(smax, std::abs(wi[MX]) + fast_speed(eos, wi));
    }
    double dt = setup.cfl * dx / smax;
    if (t + dt >= t_end) dt = t_end - t;
    if (!(dt > 0.0)) break;
    // SSP-RK2 (Heun): u1 = u + dt L(u); u = (u + u1 + dt L(u1))/2. First order: Euler.
    compute_rhs(u);
    for (int i = 0; i < n; ++i)
      for (int k = 0; k < NVAR; ++k) u1[i + ng][k] = u[i + ng][k] + dt * rhs[i][k];
    if (setup.second_order) {
      compute_rhs(u1);
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < NVAR; ++k)
          u[i + ng][k] = 0.5 * (u[i + ng][k] + u1[i + ng][k] + dt * rhs[i][k]);
    } else {
      for (int i = 0; i < n; ++i) u[i + ng] = u1[i + ng];
    }
    t += dt;
    if (++steps > 10000000) throw std::runtime_error("solve_shock_tube_grid: too many steps");
  }

  GridState out;
  out.x = initial.x;
  for (auto* v : {&out.rho, &out.vx, &out.vy, &out.vz, &out.by, &out.bz, &out.p}) v->resize(n);
  for (int i = 0; i < n; ++i) {
    const Vec wi = to_primitive(eos, u[i + ng]);
    out.rho[i] = wi[RHO]; out.vx[i] = wi[MX]; out.vy[i] = wi[MY]; out.vz[i] = wi[MZ];
    out.by[i] = wi[BY]; out.bz[i] = wi[BZ]; out.p[i] = wi[EN];
  }
  return out;
}

GridState solve_shock_tube_grid(const GridShockTube& setup, int ncells, double t_end,
                                bool isothermal, double gamma_or_cs, double bx) {
  require(ncells >= 4, "ncells must be >= 4, got " + std::to_string(ncells));
  require(setup.xmax > setup.xmin, "xmax must exceed xmin");
  GridState init;
  const double dx = (setup.xmax - setup.xmin) / ncells;
  for (int i = 0; i < ncells; ++i) {
    const double x = setup.xmin + (i + 0.5) * dx;
    const GridPrimitive& s = x < setup.x0 ? setup.left : setup.right;
    init.x.push_back(x);
    init.rho.push_back(s.rho); init.vx.push_back(s.vx); init.vy.push_back(s.vy);
    init.vz.push_back(s.vz); init.by.push_back(s.by); init.bz.push_back(s.bz);
    init.p.push_back(isothermal ? gamma_or_cs * gamma_or_cs * s.rho : s.p);
  }
  return evolve_grid_mhd(setup, init, t_end, isothermal, gamma_or_cs, bx);
}

GridProblem standard_shock_tube(const std::string& name) {
  GridProblem g;
  GridShockTube& s = g.setup;
  s.xmin = -0.5; s.xmax = 0.5; s.x0 = 0.0;
  const double r4pi = std::sqrt(4.0 * std::acos(-1.0));  // Gaussian -> Heaviside-Lorentz
  if (name == "briowu" || name == "briowu_iso") {
    s.left = GridPrimitive{1.0, 0, 0, 0, 1.0, 0, 1.0};
    s.right = GridPrimitive{0.125, 0, 0, 0, -1.0, 0, 0.1};
    g.t_end = 0.1;
    g.bx = 0.75;
    g.isothermal = name == "briowu_iso";
    g.gamma_or_cs = g.isothermal ? 1.0 : 2.0;
  } else if (name == "rj2a") {
    s.left = GridPrimitive{1.08, 1.2, 0.01, 0.5, 3.6 / r4pi, 2.0 / r4pi, 0.95};
    s.right = GridPrimitive{1.0, 0, 0, 0, 4.0 / r4pi, 2.0 / r4pi, 1.0};
    g.t_end = 0.2;
    g.bx = 2.0 / r4pi;
    g.isothermal = false;
    g.gamma_or_cs = 5.0 / 3.0;
  } else if (name == "rj1a") {
    s.left = GridPrimitive{1.0, 10.0, 0, 0, 5.0 / r4pi, 0, 20.0};
    s.right = GridPrimitive{1.0, -10.0, 0, 0, 5.0 / r4pi, 0, 1.0};
    g.t_end = 0.08;
    g.bx = 5.0 / r4pi;
    g.isothermal = false;
    g.gamma_or_cs = 5.0 / 3.0;
  } else {
    throw std::invalid_argument("standard_shock_tube: unknown problem '" + name +
                                "' (known: briowu, rj2a, rj1a, briowu_iso)");
  }
  return g;
}

}  // namespace spmode
