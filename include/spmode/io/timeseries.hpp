#pragma once
// CSV time series of global diagnostics, one row per output. Each row is formatted whole
// and handed to the OS in one append-mode write, so a run that stops (or crashes) keeps
// every row it wrote and never a half row.
//
// Columns: time, ekin, etherm, emag, etot, px, py, pz, divb_err_mean, divb_err_max,
// then the extra columns named at construction. Numbers use 17 significant digits.
#include <string>
#include <vector>

namespace spmode {

struct TimeSeriesRow {
  double time = 0.0;
  double ekin = 0.0;
  double etherm = 0.0;
  double emag = 0.0;
  double etot = 0.0;
  double px = 0.0, py = 0.0, pz = 0.0;
  double divb_err_mean = 0.0;  // mean of h |div B| / |B|
  double divb_err_max = 0.0;
  std::vector<double> extras;  // one value per extra column, in order
};

class TimeSeriesWriter {
 public:
  enum class Mode {
    truncate,  // start a new file with the header row
    append,    // continue an existing file (a restart); its header must match
  };

  // Throws std::runtime_error naming the path if the file cannot be opened, an extra
  // column name is empty or holds a comma/quote/newline, or (append) the header differs.
  TimeSeriesWriter(std::string path, std::vector<std::string> extra_columns = {},
                   Mode mode = Mode::truncate);
  ~TimeSeriesWriter();
  TimeSeriesWriter(const TimeSeriesWriter&) = delete;
  TimeSeriesWriter& operator=(const TimeSeriesWriter&) = delete;
  TimeSeriesWriter(TimeSeriesWriter&& other) noexcept;
  TimeSeriesWriter& operator=(TimeSeriesWriter&& other) noexcept;

  // Writes one row; throws if row.extras has the wrong length or the write fails.
  void append(const TimeSeriesRow& row);

  const std::string& path() const { return path_; }
  std::string header() const;  // the header line, without newline
  static const std::vector<std::string>& base_columns();

 private:
  void write_all(const std::string& text);

  std::string path_;
  std::vector<std::string> extra_columns_;
  int fd_ = -1;
};

// A restart from the snapshot at time t continues the file: rows at or after t (written by
// the earlier run after that snapshot, or its row for t itself, which the restart writes
// again) are dropped, atomically (temporary file, then rename), and so is a last row
// without its newline (torn by a crash). No file: nothing to do.
// Returns the number of rows dropped; throws std::runtime_error naming the path on I/O errors.
int drop_timeseries_rows_from(const std::string& path, double t);

}  // namespace spmode
