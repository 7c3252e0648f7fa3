// Case files: every bad input gives one message naming file:line, the key and the value;
// good files give the expected values and defaults; overrides; resolved_toml round trip.
#include <doctest/doctest.h>

#include <cmath>
#include <numbers>
#include <string>
#include <vector>

#include "spmode/case.hpp"

using namespace spmode;

#ifndef SPMODE_SOURCE_DIR
#define SPMODE_SOURCE_DIR "."
#endif

namespace {

const std::string kBase =
    "[scene]\n"
    "dim = 1\n"
    "n = 16\n"
    "t_end = 1.0\n"
    "ic = \"uniform\"\n";

// The message of the CaseError that parsing `text` throws ("" when none is thrown).
std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse_case(text, "x.toml", overrides);
  } catch (const CaseError& e) {
    return e.what();
  }
  return "";
}

// 1-based number of the line holding the marker "#<-".
int marked_line(const std::string& text) {
  const auto pos = text.find("#<-");
  int line = 1;
  for (std::size_t i = 0; i < pos; ++i) line += text[i] == '\n';
  return line;
}

struct BadInput {
  std::string text;    // the whole case file; the offending line is marked "#<-"
  std::string key;     // full dotted key the message must name
  std::string value;   // the offending value as printed
  std::string allowed; // a piece of the "what is allowed" part
};

std::string scene_with(const std::string& replace_key, const std::string& line) {
  // kBase with the line of `replace_key` replaced (or, if "", the line appended).
  std::string out;
  std::size_t start = 0;
  bool replaced = false;
  while (start < kBase.size()) {
    const auto end = kBase.find('\n', start);
    std::string l = kBase.substr(start, end - start);
    if (!replace_key.empty() && l.rfind(replace_key + " =", 0) == 0) {
      l = line;
      replaced = true;
    }
    out += l + "\n";
    start = end + 1;
  }
  if (!replaced) out += line + "\n";
  return out;
}

const std::vector<BadInput> kBadInputs = {
    // [scene]
    {scene_with("dim", "dim = 4 #<-"), "scene.dim", "4", "1, 2 or 3"},
    {scene_with("dim", "dim = 2.0 #<-"), "scene.dim", "2.0", "1, 2 or 3"},
    {scene_with("n", "n = 1 #<-"), "scene.n", "1", "[2, 100000000]"},
    {scene_with("n", "n = \"many\" #<-"), "scene.n", "\"many\"", "integer"},
    {scene_with("t_end", "t_end = 0 #<-"), "scene.t_end", "0", "> 0"},
    {scene_with("t_end", "t_end = -1.5 #<-"), "scene.t_end", "-1.5", "> 0"},
    {scene_with("ic", "ic = \"vortex\" #<-"), "scene.ic", "\"vortex\"",
     "uniform, pulse, wave, shock_tube, noise"},
    {scene_with("", "box_max = [-3.0] #<-"), "scene.box_max", "[-3.0]", "exceed box_min"},
    {scene_with("", "box_min = [1.0, 2.0] #<-"), "scene.box_min", "[1.0, 2.0]",
     "array of 1 number"},
    {scene_with("", "periodic = \"yes\" #<-"), "scene.periodic", "\"yes\"", "booleans"},
    {scene_with("", "lattice = \"close_packed\" #<-"), "scene.lattice", "\"close_packed\"",
     "only for dim = 3"},
    {scene_with("", "lattice = \"hex\" #<-"), "scene.lattice", "\"hex\"", "cubic, close_packed"},
    {scene_with("", "rho0 = 0 #<-"), "scene.rho0", "0", "> 0"},
    {scene_with("", "nx = 3 #<-"), "scene.nx", "3", "unknown key"},
    {kBase + "[scene.wave]\nmode = \"sound\" #<-\n", "scene.wave.mode", "\"sound\"",
     "slow, alfven, fast"},
    {kBase + "[scene.wave]\nkx_index = 9 #<-\n", "scene.wave.kx_index", "9", "[0, 8]"},
    {kBase + "[scene.wave]\nky_index = 1 #<-\n", "scene.wave.ky_index", "1", "dim = 1"},
    {kBase + "[scene.wave]\nkx_index = 0 #<-\n", "scene.wave.kx_index", "0",
     "at least one"},
    {kBase + "[scene.wave]\namplitude = 0.0 #<-\n", "scene.wave.amplitude", "0.0", "(0, 1]"},
    {kBase + "[scene.wave]\nstanding = \"no\" #<-\n", "scene.wave.standing", "\"no\"",
     "true or false"},
    {kBase + "[scene.pulse]\nwidth = -1 #<-\n", "scene.pulse.width", "-1", "> 0"},
    {kBase + "[scene.pulse]\nshape = \"gauss\" #<-\n", "scene.pulse.shape", "\"gauss\"",
     "unknown key"},
    {kBase + "[scene.shock_tube]\nx0 = 5.0 #<-\n", "scene.shock_tube.x0", "5.0", "(-2, 2)"},
    {kBase + "[scene.shock_tube]\nleft = { rho = -1.0 } #<-\n", "scene.shock_tube.left.rho",
     "-1.0", "> 0"},
    {kBase + "[scene.shock_tube]\nleft = { rho = 1.0, p = 3.0 } #<-\n",
     "scene.shock_tube.left.p", "3.0", "cs^2 rho"},
    {kBase + "[scene.shock_tube]\nright = { rho = 1.0, v = [1, 2] } #<-\n",
     "scene.shock_tube.right.v", "[1, 2]", "array of 3 numbers"},
    {kBase + "[scene.shock_tube]\nright = { rho = 1.0, T = 2 } #<-\n",
     "scene.shock_tube.right.T", "2", "unknown key"},
    {kBase + "[scene.noise]\namplitude = -0.1 #<-\n", "scene.noise.amplitude", "-0.1", ">= 0"},
    {kBase + "[scene.noise]\nseed = -1 #<-\n", "scene.noise.seed", "-1", ">= 0"},
    {kBase + "wave = 3 #<-\n", "scene.wave", "3", "must be a table"},
    // [physics]
    {kBase + "[physics]\nkernel = \"foo\" #<-\n", "physics.kernel", "\"foo\"",
     "must be one of cubic, quintic, gaussian, wendland2, wendland4"},
    {kBase + "[physics]\nscheme = \"sph\" #<-\n", "physics.scheme", "\"sph\"", "spm, gspm"},
    {kBase + "[physics]\nhfact = -1 #<-\n", "physics.hfact", "-1", "(0, 10]"},
    {kBase + "[physics]\nxi = 3.0 #<-\n", "physics.xi", "3.0", "[0, 2]"},
    {kBase + "[physics]\nxi = \"half\" #<-\n", "physics.xi", "\"half\"", "[0, 2]"},
    {kBase + "[physics]\nxi = nan #<-\n", "physics.xi", "nan", "[0, 2]"},
    {kBase + "[physics]\nxi_policy = \"beta_ramp\"\nxi = 0.5 #<-\n", "physics.xi", "0.5",
     "beta_ramp"},
    {kBase + "[physics]\nxi_policy = \"ramp\" #<-\n", "physics.xi_policy", "\"ramp\"",
     "constant, beta_ramp"},
    {kBase + "[physics]\nfixed_h = 1 #<-\n", "physics.fixed_h", "1", "true or false"},
    {kBase + "[physics]\nh_tolerance = 0.5 #<-\n", "physics.h_tolerance", "0.5", "(0, 0.01]"},
    {kBase + "[physics]\nskin_fraction = 1.5 #<-\n", "physics.skin_fraction", "1.5", "[0, 1]"},
    {kBase + "[physics]\neos = \"polytropic\" #<-\n", "physics.eos", "\"polytropic\"",
     "isothermal, adiabatic"},
    {kBase + "[physics]\ncs = 0 #<-\n", "physics.cs", "0", "> 0"},
    {kBase + "[physics]\ngamma = 1.0 #<-\n", "physics.gamma", "1.0", "(1, 10]"},
    {kBase + "[physics]\nbeta = 0 #<-\n", "physics.beta", "0", "> 0"},
    {kBase + "[physics]\nb0 = -2.0 #<-\n", "physics.b0", "-2.0", ">= 0"},
    {kBase + "[physics]\nbeta = 1.0\nb0 = 1.0 #<-\n", "physics.b0", "1.0", "physics.beta"},
    {kBase + "[physics]\nb_direction = [0, 0, 0] #<-\n", "physics.b_direction", "[0, 0, 0]",
     "non-zero"},
    {kBase + "[physics]\nb_direction = [1, 0] #<-\n", "physics.b_direction", "[1, 0]",
     "array of 3 numbers"},
    {kBase + "[physics]\nb_direction = [1, 0, 0]\nb_angle = 0.3 #<-\n", "physics.b_angle",
     "0.3", "b_direction"},
    {kBase + "[physics]\nunits = \"si\" #<-\n", "physics.units", "\"si\"", "code, gaussian"},
    {kBase + "[physics]\ninduction = \"a\" #<-\n", "physics.induction", "\"a\"",
     "b_over_rho, b"},
    {kBase + "[physics]\nalpha_visc = -1 #<-\n", "physics.alpha_visc", "-1", ">= 0"},
    {kBase + "[physics]\ngspm_order = 3 #<-\n", "physics.gspm_order", "3", "1 or 2"},
    {kBase + "[physics]\ngspm_interpolation = \"spline\" #<-\n",
     "physics.gspm_interpolation", "\"spline\"", "point, linear, cubic"},
    {kBase + "[physics]\ncolour = \"red\" #<-\n", "physics.colour", "\"red\"", "unknown key"},
    // [integrator]
    {kBase + "[integrator]\nmethod = \"rk4\" #<-\n", "integrator.method", "\"rk4\"",
     "erk, cvode, leapfrog, bdf"},
    {kBase + "[integrator]\nrtol = 1.5 #<-\n", "integrator.rtol", "1.5", "(0, 1)"},
    {kBase + "[integrator]\nrtol = 0 #<-\n", "integrator.rtol", "0", "(0, 1)"},
    {kBase + "[integrator]\ncfl = 0 #<-\n", "integrator.cfl", "0", "(0, 1]"},
    {kBase + "[integrator]\ncfl = 1.5 #<-\n", "integrator.cfl", "1.5", "(0, 1]"},
    {kBase + "[integrator]\ntable = \"\" #<-\n", "integrator.table", "\"\"", "non-empty"},
    {kBase + "[integrator]\natol = { position = 1e-8, speed = 1 } #<-\n",
     "integrator.atol.speed", "1", "unknown key"},
    {kBase + "[integrator]\natol = { position = -1.0 } #<-\n", "integrator.atol.position",
     "-1.0", "> 0"},
    {kBase + "[integrator]\natol = 1e-8 #<-\n", "integrator.atol", "1e-08", "must be a table"},
    {kBase + "[integrator]\nmax_steps = 0 #<-\n", "integrator.max_steps", "0", ">= 1"},
    {kBase + "[integrator]\nfixed_dt = -0.1 #<-\n", "integrator.fixed_dt", "-0.1", ">= 0"},
    // [output]
    {kBase + "[output]\ntimes = [0.5, 0.2] #<-\n", "output.times", "[0.5, 0.2]",
     "strictly increasing"},
    {kBase + "[output]\ntimes = [2.0] #<-\n", "output.times", "[2.0]", "t_end = 1"},
    {kBase + "[output]\ncount = 5\ninterval = 0.1 #<-\n", "output.interval", "0.1",
     "output.count"},
    {kBase + "[output]\ncount = 0 #<-\n", "output.count", "0", "[1, 1000000]"},
    {kBase + "[output]\nfields = [\"density\", \"vorticity\"] #<-\n", "output.fields",
     "\"vorticity\"", "density"},
    {kBase + "[output]\ndir = 3 #<-\n", "output.dir", "3", "string"},
    {kBase + "[output]\ntimeseries = \"on\" #<-\n", "output.timeseries", "\"on\"",
     "true or false"},
    // top level
    {kBase + "[foo] #<-\nbar = 1\n", "foo", "{ bar = 1 }", "unknown section"},
    {kBase + "verbose = true #<-\n", "scene.verbose", "true", "unknown key"},
};

}  // namespace

TEST_CASE("case: each bad input gives one message naming file:line and key and value and the rule") {
  for (const auto& bad : kBadInputs) {
    SUBCASE((bad.key + " = " + bad.value).c_str()) {
      const std::string msg = error_of(bad.text);
      INFO("input:\n" << bad.text << "message: " << msg);
      const std::string where = "x.toml:" + std::to_string(marked_line(bad.text)) + ": ";
      CHECK(msg.rfind(where, 0) == 0);  // the message starts with file:line
      CHECK(msg.find(bad.key) != std::string::npos);
      CHECK(msg.find(bad.value) != std::string::npos);
      CHECK(msg.find(bad.allowed) != std::string::npos);
      CHECK(msg.find('\n') == std::string::npos);  // one line
    }
  }
}

TEST_CASE("case: missing required keys and syntax errors") {
  SUBCASE("missing scene.n names the key and the [scene] line") {
    const std::string msg = error_of("[scene]\ndim = 1\nt_end = 1.0\nic = \"uniform\"\n");
    CHECK(msg.rfind("x.toml:1: scene.n is missing", 0) == 0);
  }
  for (const char* key : {"dim", "t_end", "ic"}) {
    SUBCASE(key) {
      const std::string msg = error_of(scene_with(key, "# removed"));
      CHECK(msg.find(std::string("scene.") + key + " is missing") != std::string::npos);
    }
  }
  SUBCASE("no [scene] at all") {
    CHECK(error_of("[physics]\nxi = 0.5\n").find("[scene] is missing") != std::string::npos);
  }
  SUBCASE("a TOML syntax error keeps the line") {
    const std::string msg = error_of(kBase + "[physics]\nxi = = 2\n");
    CHECK(msg.rfind("x.toml:7: TOML syntax error", 0) == 0);
  }
  SUBCASE("an unreadable file names the path") {
    try {
      load_case("/nonexistent/case.toml");
      FAIL("no error for a missing file");
    } catch (const CaseError& e) {
      CHECK(std::string(e.what()).find("/nonexistent/case.toml") != std::string::npos);
    }
  }
}

TEST_CASE("case: the example file gives the expected values and defaults") {
  const CaseConfig c = load_case(SPMODE_SOURCE_DIR "/cases/example.toml");
  CHECK(c.scene.dim == 2);
  CHECK(c.scene.n == 32);
  CHECK(c.scene.dx == 0.125);                   // 4 / 32, exact in binary
  CHECK(c.scene.counts == std::array<int, 3>{32, 16, 1});  // round(2 / 0.125)
  CHECK(c.scene.num_particles() == 512);
  CHECK(c.scene.periodic == std::array<bool, 3>{true, true, true});
  CHECK(c.scene.ic == InitialCondition::wave);
  CHECK(c.scene.wave.mode == WaveMode::slow);
  CHECK(c.scene.wave.amplitude == 1e-4);
  CHECK(c.physics.kernel == KernelKind::quintic);
  CHECK(c.physics.hfact == 1.0);
  CHECK(c.physics.xi == 0.5);
  CHECK(c.physics.gamma == doctest::Approx(5.0 / 3.0));  // untouched default
  CHECK(c.physics_extra.skin_fraction == 0.1);            // untouched default
  // beta = 2P/B^2 with P = cs^2 rho0 = 1 and beta = 2 gives |B0| = 1 along x (b_angle 0).
  const auto b = c.background_field();
  CHECK(b[0] == doctest::Approx(1.0).epsilon(1e-15));
  CHECK(b[1] == 0.0);
  CHECK(c.integrator.rtol == 1e-8);
  CHECK(c.atol_given == std::array<bool, 4>{false, true, false, false});
  CHECK(c.integrator.atol[1] == 1e-12);
  // Default rule: eps = amplitude * c_f / c_f = 1e-4; c_f = sqrt(cs^2 + vA^2) = sqrt(2).
  const double eps = 1e-4, cf = std::sqrt(2.0);
  CHECK(c.integrator.atol[0] == doctest::Approx(1e-8 * eps * 0.125));
  CHECK(c.integrator.atol[2] == doctest::Approx(1e-8 * eps * cf));  // max(|B0|, sqrt(rho0) cf)/rho0
  CHECK(c.integrator.atol[3] == doctest::Approx(1e-8 * eps * 2.0));
  CHECK(c.output.schedule == OutputSchedule::interval);
  CHECK(c.output.output_times(c.scene.t_end) == std::vector<double>{0.0, 0.5, 1.0, 1.5, 2.0});
  // A t_end that is no multiple of the interval is still reached and written.
  CHECK(c.output.output_times(1.2) == std::vector<double>{0.0, 0.5, 1.0, 1.2});
  CHECK(c.output.output_times(0.002) == std::vector<double>{0.0, 0.002});
  OutputConfig listed;
  listed.schedule = OutputSchedule::times;
  listed.times = {0.25, 0.5};
  CHECK(listed.output_times(1.0) == std::vector<double>{0.25, 0.5, 1.0});
  CHECK(listed.output_times(0.5) == std::vector<double>{0.25, 0.5});
  CHECK(c.output.fields.size() == 4);
  CHECK(c.output.timeseries);
  CHECK(c.source_path == SPMODE_SOURCE_DIR "/cases/example.toml");
}

TEST_CASE("case: defaults of a minimal file and derived quantities") {
  const CaseConfig c = parse_case(kBase, "min.toml");
  const PhysicsOptions defaults;
  CHECK(c.scene.box_min[0] == -2.0);
  CHECK(c.scene.box_max[0] == 2.0);
  CHECK(c.scene.dx == 0.25);
  CHECK(c.physics.hfact == defaults.hfact);
  CHECK(c.physics.xi == defaults.xi);
  CHECK(c.physics.kernel == defaults.kernel);
  CHECK(c.background_field() == std::array<double, 3>{0.0, 0.0, 0.0});  // no beta, no b0
  CHECK(c.output.dir == "out");
  CHECK(c.output.output_times(1.0).size() == 11);  // count = 10 -> t = 0, 0.1, ..., 1
  CHECK(c.scene.noise.amplitude == 0.0);

  SUBCASE("gaussian units divide b0 by sqrt(4 pi), b_angle sets the direction") {
    const CaseConfig g = parse_case(
        kBase + "[physics]\nb0 = 2.0\nunits = \"gaussian\"\nb_angle = 0.5\n", "g.toml");
    const auto bg = g.background_field();
    const double mag = 2.0 / std::sqrt(4.0 * std::numbers::pi);
    CHECK(bg[0] == doctest::Approx(mag * std::cos(0.5)).epsilon(1e-14));
    CHECK(bg[1] == doctest::Approx(mag * std::sin(0.5)).epsilon(1e-14));
  }
  SUBCASE("ic = noise gets a positive default amplitude") {
    const CaseConfig n = parse_case(scene_with("ic", "ic = \"noise\""), "n.toml");
    CHECK(n.scene.noise.amplitude == 0.01);
  }
  SUBCASE("isothermal shock tube fills p = cs^2 rho") {
    const CaseConfig s = parse_case(
        scene_with("ic", "ic = \"shock_tube\"") +
            "[physics]\ncs = 2.0\n[scene.shock_tube]\nright = { rho = 0.25, B = [0.75, 1, 0] }\n",
        "s.toml");
    CHECK(s.scene.shock_tube.right.p == 4.0 * 0.25);
    CHECK(s.scene.shock_tube.left.p == 4.0 * 1.0);
    CHECK(s.scene.shock_tube.right.B[0] == 0.75);
    CHECK(s.scene.shock_tube.x0 == 0.0);
  }
}

TEST_CASE("case: overrides apply and are validated and name --set") {
  SUBCASE("numbers, bare words and new sub-tables") {
    const CaseConfig c =
        parse_case(kBase, "x.toml",
                   {"physics.xi=0.75", "physics.scheme=gspm", "scene.ic = wave",
                    "scene.wave.amplitude=1e-3", "integrator.atol.position=1e-9",
                    "output.times=[0.5, 1.0]"});
    CHECK(c.physics.xi == 0.75);
    CHECK(c.physics.scheme == Scheme::gspm);
    CHECK(c.scene.ic == InitialCondition::wave);
    CHECK(c.scene.wave.amplitude == 1e-3);
    CHECK(c.integrator.atol[0] == 1e-9);
    CHECK(c.atol_given[0]);
    CHECK(c.output.times == std::vector<double>{0.5, 1.0});
  }
  SUBCASE("an override replaces the file's value") {
    const CaseConfig c = parse_case(kBase, "x.toml", {"scene.n=64"});
    CHECK(c.scene.n == 64);
    CHECK(c.scene.dx == 4.0 / 64);
  }
  SUBCASE("an out-of-range override") {
    const std::string msg = error_of(kBase, {"physics.xi=5"});
    CHECK(msg == "--set: physics.xi = 5: must be a number in [0, 2]");
  }
  SUBCASE("a bad enum override") {
    const std::string msg = error_of(kBase, {"physics.kernel=foo"});
    CHECK(msg.rfind("--set: physics.kernel = \"foo\": must be one of", 0) == 0);
  }
  SUBCASE("an unknown key") {
    const std::string msg = error_of(kBase, {"physics.colour=red"});
    CHECK(msg.rfind("--set: physics.colour = \"red\": unknown key", 0) == 0);
  }
  SUBCASE("an unknown section") {
    CHECK(error_of(kBase, {"solver.rtol=1e-3"}).rfind("--set: solver", 0) == 0);
  }
  SUBCASE("malformed overrides") {
    CHECK(error_of(kBase, {"physics.xi"}).find("expected section.key=value") !=
          std::string::npos);
    CHECK(error_of(kBase, {"xi=0.5"}).find("must name a section and a key") !=
          std::string::npos);
    CHECK(error_of(kBase, {"scene.n.x=3"}).find("scene.n is not a table") != std::string::npos);
    CHECK(error_of(kBase, {"output.times=[1,"}).find("not a valid TOML value") !=
          std::string::npos);
  }
}

TEST_CASE("case: resolved_toml re-parses to the same configuration") {
  const std::vector<std::string> texts = {
      kBase,
      scene_with("ic", "ic = \"pulse\"") + "[physics]\nfixed_h = false\nxi_policy = \"beta_ramp\"\n"
          "b0 = 0.3\nunits = \"gaussian\"\nb_direction = [1, 1, 0]\n[output]\ntimes = [0.1, 0.7]\n",
      scene_with("ic", "ic = \"shock_tube\"") +
          "[physics]\neos = \"adiabatic\"\ngamma = 2.0\n[scene.shock_tube]\nx0 = 0.3\n"
          "left = { rho = 1.0, p = 1.0, B = [0.75, 1.0, 0.0] }\n"
          "right = { rho = 0.125, p = 0.1, B = [0.75, -1.0, 0.0] }\n"
          "[integrator]\nmethod = \"leapfrog\"\nfixed_dt = 1e-3\n[output]\ncount = 3\n",
      "[scene]\ndim = 3\nn = 8\nt_end = 0.1\nic = \"noise\"\nlattice = \"close_packed\"\n"
      "periodic = [true, false, true]\nbox_max = [2, 2, 3]\n[scene.noise]\nseed = 7\n",
  };
  std::vector<std::string> sources{"a", "b", "c", "d"};
  {
    const CaseConfig ex = load_case(SPMODE_SOURCE_DIR "/cases/example.toml");
    CHECK(parse_case(ex.resolved_toml(), ex.source_path).resolved_toml() == ex.resolved_toml());
  }
  for (std::size_t i = 0; i < texts.size(); ++i) {
    CAPTURE(texts[i]);
    const CaseConfig a = parse_case(texts[i], sources[i]);
    const std::string resolved = a.resolved_toml();
    const CaseConfig b = parse_case(resolved, sources[i]);
    CAPTURE(resolved);
    // The resolved text prints every field exactly (shortest round-trip form), so equal texts mean equal
    // fields; the spot checks guard against a field the text would leave out.
    CHECK(b.resolved_toml() == resolved);
    CHECK(b.scene.counts == a.scene.counts);
    CHECK(b.scene.dx == a.scene.dx);
    CHECK(b.scene.periodic == a.scene.periodic);
    CHECK(b.physics.xi_policy == a.physics.xi_policy);
    CHECK(b.physics.fixed_h == a.physics.fixed_h);
    CHECK(b.physics_extra.b0 == a.physics_extra.b0);
    CHECK(b.physics_extra.units == a.physics_extra.units);
    CHECK(b.background_field() == a.background_field());
    CHECK(b.integrator.atol == a.integrator.atol);
    CHECK(b.integrator.method == a.integrator.method);
    CHECK(b.output.output_times(b.scene.t_end) == a.output.output_times(a.scene.t_end));
    CHECK(b.scene.shock_tube.left.B == a.scene.shock_tube.left.B);
    CHECK(b.scene.noise.seed == a.scene.noise.seed);
  }
}
