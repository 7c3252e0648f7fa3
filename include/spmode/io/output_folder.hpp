#pragma once
// An output folder owned by one run: a lock that a second run into the same folder finds
// at once, and the list of files an earlier run left there (so that a run can refuse to
// mix its files with another run's, or remove them only when told to).
#include <stdexcept>
#include <string>
#include <vector>

namespace spmode {

struct OutputFolderError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The files of a run in `dir`, by name, sorted: snap_NNNN.h5, last_good.h5,
// timeseries.csv and the temporary files of those (*.tmp). Nothing else in the folder
// counts (a user's own notes or plots stay). Empty if `dir` does not exist.
std::vector<std::string> run_files_in(const std::string& dir);

// "snap_0000.h5 ... snap_0006.h5 (7 snapshots), timeseries.csv": a short description of
// run_files_in()'s list for messages.
std::string describe_run_files(const std::vector<std::string>& names);

// The index NNNN of "snap_NNNN.h5", or -1 for any other name.
int snapshot_index(const std::string& name);

// Holds the lock DIR/.spmode.lock (an advisory flock, released by the kernel when the
// process ends in any way, SIGKILL included) from construction to destruction. The lock
// file holds the owner's pid, host, start time and `owner` text, which a second run
// names when it is refused. Creates `dir` if needed; if it created it and the run wrote
// nothing there, the destructor removes it again.
class OutputFolder {
 public:
  OutputFolder(const std::string& dir, const std::string& owner);
  ~OutputFolder();
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  const std::string& dir() const { return dir_; }
  std::string lock_path() const;

 private:
  std::string dir_;
  int fd_ = -1;
  bool created_dir_ = false;
};

}  // namespace spmode
