// Writes the 1D grid MHD reference solution of a standard shock tube as CSV
// (include/spmode/analysis/grid_mhd.hpp, docs/riemann.md):
//   reference_shocktube --problem briowu|rj2a|rj1a|briowu_iso --cells N --out file.csv
// Columns: x, rho, vx, vy, vz, by, bz, p (code units, mu0 = 1) at the problem's end time.
#include <cstdio>
#include <exception>
#include <fstream>
#include <iostream>
#include <string>

#include "spmode/analysis/grid_mhd.hpp"

int main(int argc, char** argv) {
  std::string problem = "briowu", out;
  int cells = 4000;
  double t_override = -1.0;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string a = argv[i];
      auto value = [&]() -> std::string {
        if (i + 1 >= argc) throw std::invalid_argument("missing value after " + a);
        return argv[++i];
      };
      if (a == "--problem") problem = value();
      else if (a == "--cells") cells = std::stoi(value());
      else if (a == "--out") out = value();
      else if (a == "--t") t_override = std::stod(value());
      else throw std::invalid_argument("unknown argument '" + a +
                                       "' (use --problem NAME --cells N --out FILE [--t T])");
    }
    if (out.empty()) throw std::invalid_argument("--out FILE is required");
    spmode::GridProblem g = spmode::standard_shock_tube(problem);
    const double t_end = t_override >= 0.0 ? t_override : g.t_end;
    const spmode::GridState s =
        spmode::solve_shock_tube_grid(g.setup, cells, t_end, g.isothermal, g.gamma_or_cs, g.bx);
    std::ofstream f(out);
    if (!f) throw std::runtime_error("cannot open '" + out + "' for writing");
    f << "# " << problem << " grid MHD reference (HLLD, minmod, SSP-RK2), cells = " << cells
      << ", t = " << t_end << ", bx = " << g.bx << (g.isothermal ? ", cs = " : ", gamma = ")
      << g.gamma_or_cs << "\nx,rho,vx,vy,vz,by,bz,p\n";
    f.precision(12);
    for (std::size_t i = 0; i < s.x.size(); ++i)
      f << s.x[i] << ',' << s.rho[i] << ',' << s.vx[i] << ',' << s.vy[i] << ',' << s.vz[i] << ','
        << s.by[i] << ',' << s.bz[i] << ',' << s.p[i] << '\n';
    std::cout << "wrote " << out << " (" << problem << ", " << cells << " cells, t = " << t_end << ")\n";
  } catch (const std::exception& e) {
    std::cerr << "reference_shocktube: " << e.what() << '\n';
    return 1;
  }
  return 0;
}
