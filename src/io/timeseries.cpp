// CSV time series writer: POSIX append-mode writes of whole rows.
#include "spmode/io/timeseries.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <utility>

namespace spmode {

namespace {

std::string format_number(double x) {
  if (std::isnan(x)) return "nan";
  if (std::isinf(x)) return x > 0 ? "inf" : "-inf";
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.17g", x);
  return buf;
}

}  // namespace

const std::vector<std::string>& TimeSeriesWriter::base_columns() {
  static const std::vector<std::string> names{"time", "ekin", "etherm", "emag", "etot", "px",
                                              "py", "pz", "divb_err_mean", "divb_err_max"};
  return names;
}

std::string TimeSeriesWriter::header() const {
  std::string h;
  for (const auto& name : base_columns()) h += (h.empty() ? "" : ",") + name;
  for (const auto& name : extra_columns_) h += "," + name;
  return h;
}

TimeSeriesWriter::TimeSeriesWriter(std::string path, std::vector<std::string> extra_columns,
                                   Mode mode)
    : path_(std::move(path)), extra_columns_(std::move(extra_columns)) {
  for (const auto& name : extra_columns_)
    if (name.empty() || name.find_first_of(",\"\n\r") != std::string::npos)
      throw std::runtime_error("time series " + path_ + ": column name \"" + name +
                               "\" must be non-empty without commas, quotes or newlines");
  bool write_header = true;
  if (mode == Mode::append) {
    std::ifstream existing(path_);
    std::string first_line;
    if (existing && std::getline(existing, first_line)) {
      if (first_line != header())
        throw std::runtime_error("time series " + path_ + ": cannot append, its header \"" +
                                 first_line + "\" differs from \"" + header() + "\"");
      write_header = false;
    }
  }
  const int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (mode == Mode::truncate ? O_TRUNC : 0);
  fd_ = ::open(path_.c_str(), flags, 0644);
  if (fd_ < 0)
    throw std::runtime_error("time series " + path_ + ": cannot open: " + std::strerror(errno));
  if (write_header) write_all(header() + "\n");
}

TimeSeriesWriter::~TimeSeriesWriter() {
  if (fd_ >= 0) ::close(fd_);
}

TimeSeriesWriter::TimeSeriesWriter(TimeSeriesWriter&& other) noexcept
    : path_(std::move(other.path_)),
      extra_columns_(std::move(other.extra_columns_)),
      fd_(std::exchange(other.fd_, -1)) {}

TimeSeriesWriter& TimeSeriesWriter::operator=(TimeSeriesWriter&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    path_ = std::move(other.path_);
    extra_columns_ = std::move(other.extra_columns_);
    fd_ = std::exchange(other.fd_, -1);
  }
  return *this;
}

void TimeSeriesWriter::write_all(const std::string& text) {
  if (fd_ < 0) throw std::runtime_error("time series " + path_ + ": writer is closed");
  // One write() call for the whole row; loop only if the OS accepted part of it. A row
  // that cannot be written whole (a full disk) is cut off again, so the file ends with
  // the last complete row.
  struct stat st {};
  const off_t before = ::fstat(fd_, &st) == 0 ? st.st_size : -1;
  std::size_t done = 0;
  while (done < text.size()) {
    const ssize_t n = ::write(fd_, text.data() + done, text.size() - done);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int err = errno;
      if (done > 0 && before >= 0 && ::ftruncate(fd_, before) != 0) {
        // the torn row stays; the message says so
        throw std::runtime_error("time series " + path_ + ": write failed: " + std::strerror(err) +
                                 (err == ENOSPC ? " (the disk is full)" : "") +
                                 "; its last row is incomplete");
      }
      throw std::runtime_error("time series " + path_ + ": write failed: " + std::strerror(err) +
                               (err == ENOSPC ? " (the disk is full)" : "") +
                               "; the rows before it are intact");
    }
    done += static_cast<std::size_t>(n);
  }
}

void TimeSeriesWriter::append(const TimeSeriesRow& row) {
  if (row.extras.size() != extra_columns_.size())
    throw std::runtime_error("time series " + path_ + ": row has " +
                             std::to_string(row.extras.size()) + " extra values, expected " +
                             std::to_string(extra_columns_.size()));
  std::string line;
  for (double x : {row.time, row.ekin, row.etherm, row.emag, row.etot, row.px, row.py, row.pz,
                   row.divb_err_mean, row.divb_err_max}) {
    if (!line.empty()) line += ',';
    line += format_number(x);
  }
  for (double x : row.extras) {
    line += ',';
    line += format_number(x);
  }
  line += '\n';
  write_all(line);
}

int drop_timeseries_rows_from(const std::string& path, double t) {
  std::ifstream in(path);
  if (!in) return 0;
  std::string text, line;
  int dropped = 0;
  const double cut = t - 1e-12 * std::max(1.0, std::abs(t));  // round-off of the output times
  for (bool first = true; std::getline(in, line); first = false) {
    if (in.eof() && !first) {  // a last row without its newline: torn by a crash, dropped
      ++dropped;
      break;
    }
    if (!first && !line.empty()) {
      char* end = nullptr;
      const double row_t = std::strtod(line.c_str(), &end);
      if (end != line.c_str() && row_t >= cut) {
        ++dropped;
        continue;
      }
    }
    text += line + "\n";
  }
  if (in.bad()) throw std::runtime_error("time series " + path + ": cannot read");
  if (dropped == 0) return 0;
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << text;
    if (!out.flush()) {
      out.close();
      std::remove(tmp.c_str());
      throw std::runtime_error("time series " + tmp + ": cannot write (is the disk full?); " + path +
                               " is unchanged");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("time series " + path + ": cannot replace: " + std::strerror(errno));
  return dropped;
}

}  // namespace spmode
