// CSV time series: header, exact numbers, rows on disk as soon as they are appended,
// appending on restart, and clear errors.
#include <doctest/doctest.h>

#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "full_disk.hpp"
#include "spmode/io/timeseries.hpp"

using namespace spmode;
namespace fs = std::filesystem;

namespace {

std::vector<std::string> lines_of(const std::string& path) {
  std::ifstream in(path);
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  return lines;
}

std::vector<double> numbers_of(const std::string& line) {
  std::vector<double> out;
  std::stringstream ss(line);
  for (std::string cell; std::getline(ss, cell, ',');) out.push_back(std::strtod(cell.c_str(), nullptr));
  return out;
}

struct Scratch {
  fs::path dir = fs::temp_directory_path() / ("spmode_test_timeseries_" + std::to_string(::getpid()));
  Scratch() { fs::create_directories(dir); }
  ~Scratch() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

TimeSeriesRow row_at(double t) {
  TimeSeriesRow r;
  r.time = t;
  r.ekin = 1.0 / 3.0 * t;
  r.etherm = std::exp(t);
  r.emag = 1e-300;
  r.etot = r.ekin + r.etherm + r.emag;
  r.px = -0.0;
  r.py = 1e17 + t;
  r.pz = std::sqrt(2.0);
  r.divb_err_mean = 1e-12 * t;
  r.divb_err_max = 3e-12 * t;
  r.extras = {0.1 * t, 42.0};
  return r;
}

}  // namespace

TEST_CASE("timeseries: header and exact values and rows on disk after each append") {
  Scratch s;
  const std::string path = (s.dir / "series.csv").string();
  TimeSeriesWriter w(path, {"dt", "steps"});
  CHECK(lines_of(path) == std::vector<std::string>{
                              "time,ekin,etherm,emag,etot,px,py,pz,divb_err_mean,divb_err_max,dt,steps"});
  for (int i = 0; i < 3; ++i) {
    const TimeSeriesRow r = row_at(0.25 * i);
    w.append(r);
    // The writer is still open: the row must already be in the file (a killed run keeps it).
    const auto lines = lines_of(path);
    REQUIRE(lines.size() == static_cast<std::size_t>(i + 2));
    const auto v = numbers_of(lines.back());
    REQUIRE(v.size() == 12);
    // 17 significant digits round-trip a double exactly.
    const std::vector<double> expected{r.time, r.ekin, r.etherm, r.emag, r.etot, r.px, r.py,
                                       r.pz, r.divb_err_mean, r.divb_err_max, r.extras[0], r.extras[1]};
    CHECK(v == expected);
  }
  TimeSeriesRow nan_row = row_at(1.0);
  nan_row.divb_err_mean = std::nan("");
  w.append(nan_row);
  CHECK(lines_of(path).back().find(",nan,") != std::string::npos);
}

TEST_CASE("timeseries: append mode continues a file with the same header") {
  Scratch s;
  const std::string path = (s.dir / "series.csv").string();
  {
    TimeSeriesWriter w(path, {"dt"});
    w.append({0.0, 1, 2, 3, 6, 0, 0, 0, 0, 0, {0.1}});
  }
  {
    TimeSeriesWriter w(path, {"dt"}, TimeSeriesWriter::Mode::append);
    w.append({1.0, 1, 2, 3, 6, 0, 0, 0, 0, 0, {0.1}});
  }
  const auto lines = lines_of(path);
  REQUIRE(lines.size() == 3);  // one header, two rows
  CHECK(numbers_of(lines[1])[0] == 0.0);
  CHECK(numbers_of(lines[2])[0] == 1.0);
  CHECK_THROWS_WITH_AS(TimeSeriesWriter(path, {"other"}, TimeSeriesWriter::Mode::append),
                       doctest::Contains("cannot append, its header"), std::runtime_error);
  // Append to a file that does not exist yet starts it with a header.
  const std::string fresh = (s.dir / "fresh.csv").string();
  TimeSeriesWriter(fresh, {}, TimeSeriesWriter::Mode::append).append(TimeSeriesRow{});
  CHECK(lines_of(fresh).size() == 2);
}

TEST_CASE("timeseries: errors name the file and the problem") {
  Scratch s;
  CHECK_THROWS_WITH_AS(TimeSeriesWriter((s.dir / "missing/dir/x.csv").string()),
                       doctest::Contains("missing/dir/x.csv: cannot open"), std::runtime_error);
  CHECK_THROWS_WITH_AS(TimeSeriesWriter((s.dir / "x.csv").string(), {"a,b"}),
                       doctest::Contains("column name \"a,b\""), std::runtime_error);
  TimeSeriesWriter w((s.dir / "y.csv").string(), {"dt"});
  TimeSeriesRow r;  // no extras, one expected
  CHECK_THROWS_WITH_AS(w.append(r), doctest::Contains("row has 0 extra values, expected 1"),
                       std::runtime_error);
}

TEST_CASE("timeseries: a restart drops the rows at and after its time, once each") {
  // A run wrote rows at t = 0, 1, 2, 3; a restart from the snapshot at t = 2 keeps 0 and 1
  // (exact times, the 1e-12 relative cut only absorbs round-off of output times).
  Scratch s;
  const std::string path = (s.dir / "series.csv").string();
  {
    TimeSeriesWriter w(path);
    for (double t : {0.0, 1.0, 2.0, 3.0}) w.append({t, 1, 2, 3, 6, 0, 0, 0, 0, 0, {}});
  }
  CHECK(drop_timeseries_rows_from(path, 2.0 * (1 + 1e-15)) == 2);
  auto lines = lines_of(path);
  REQUIRE(lines.size() == 3);
  CHECK(lines[0] == TimeSeriesWriter(path, {}, TimeSeriesWriter::Mode::append).header());
  CHECK(numbers_of(lines[2])[0] == 1.0);
  CHECK(drop_timeseries_rows_from(path, 5.0) == 0);  // nothing after: file untouched
  CHECK(lines_of(path).size() == 3);
  CHECK(drop_timeseries_rows_from((s.dir / "missing.csv").string(), 0.0) == 0);
  CHECK_FALSE(fs::exists(s.dir / "missing.csv"));
}

TEST_CASE("timeseries: a full disk ends the file with its last whole row") {
  // Rows are appended until the disk is full. The row that did not fit is cut off again,
  // the error says the write failed (and that the disk is full where it is ENOSPC), and
  // the process exits normally. The child reports through its exit code which check failed.
  spmode_test::FullDisk disk("timeseries", 8192);
  const std::string path = (disk.dir() / "timeseries.csv").string();
  const int status = disk.run_in_child([&] {
    try {
      TimeSeriesWriter w(path, {"extra"});
      for (int i = 0; i < 100000; ++i)
        w.append({0.1 * i, 1.0 / 3.0, 2.0 / 3.0, 1e-300, 1.0, -0.0, 1e300, 3.0, 0.5, 0.25, {7.0 / 9.0}});
      return 2;  // never full
    } catch (const std::runtime_error& e) {
      const std::string what = e.what();
      if (what.find("write failed") == std::string::npos) return 3;
      if (disk.mounted() && what.find("the disk is full") == std::string::npos) return 4;
      if (what.find("the rows before it are intact") == std::string::npos) return 5;
    }
    return 0;
  });
  REQUIRE(WIFEXITED(status));
  CHECK(WEXITSTATUS(status) == 0);
  std::ifstream in(path, std::ios::binary);
  std::ostringstream text;
  text << in.rdbuf();
  const std::string all = text.str();
  REQUIRE(all.size() > 1000);  // it filled most of the disk
  CHECK(all.back() == '\n');
  const auto rows = lines_of(path);
  for (std::size_t i = 1; i < rows.size(); ++i) {
    CAPTURE(i);
    REQUIRE(numbers_of(rows[i]).size() == 11);
    CHECK(numbers_of(rows[i])[0] == doctest::Approx(0.1 * (i - 1)));
  }
}

TEST_CASE("timeseries: a restart drops a torn last row left by a crash") {
  const fs::path dir = fs::temp_directory_path() / ("spmode_ts_torn_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::string path = (dir / "timeseries.csv").string();
  {
    TimeSeriesWriter w(path, {});
    for (int i = 0; i < 3; ++i) w.append({0.1 * i, 1, 2, 3, 6, 0, 0, 0, 0, 0, {}});
  }
  { std::ofstream(path, std::ios::app) << "0.3,1,2"; }  // half a row, no newline
  CHECK(drop_timeseries_rows_from(path, 0.25) == 1);
  const auto rows = lines_of(path);
  REQUIRE(rows.size() == 4);
  CHECK(numbers_of(rows[3])[0] == doctest::Approx(0.2));
  fs::remove_all(dir);
}
