#pragma once
// Shared bits of the study programs (bench/study_*.cpp): command line, CSV output, timing.
// Usage of every study: build/study_NAME [--quick] [--out DIR]   (default DIR out/study_NAME)
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>

#include <omp.h>

namespace study {

struct Args {
  bool quick = false;
  std::filesystem::path out;
};

inline Args parse_args(int argc, char** argv, const std::string& name) {
  Args a;
  a.out = "out/study_" + name;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    if (s == "--quick") {
      a.quick = true;
    } else if (s == "--out" && i + 1 < argc) {
      a.out = argv[++i];
    } else {
      std::cerr << "usage: study_" << name << " [--quick] [--out DIR]\n  unknown argument: " << s << "\n";
      std::exit(2);
    }
  }
  std::filesystem::create_directories(a.out);
  // The machine is shared and the problems are small: OpenMP barriers on oversubscribed
  // cores cost far more than they gain, so one thread unless OMP_NUM_THREADS says otherwise.
  if (!std::getenv("OMP_NUM_THREADS")) omp_set_num_threads(1);
  return a;
}

// A CSV file with a header; rows are written with full precision.
class Csv {
 public:
  Csv(const std::filesystem::path& path, const std::string& header) : path_(path), file_(path) {
    if (!file_) {
      std::cerr << "cannot write " << path << "\n";
      std::exit(1);
    }
    file_.precision(12);
    file_ << header << "\n";
  }
  template <class... T>
  void row(const T&... values) {
    int i = 0;
    ((file_ << (i++ ? "," : "") << values), ...);
    file_ << "\n";
    file_.flush();
  }
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
  std::ofstream file_;
};

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace study
