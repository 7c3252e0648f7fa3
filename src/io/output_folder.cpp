// Output folders (output_folder.hpp): the run lock and the files of earlier runs.
#include "spmode/io/output_folder.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <ctime>
#include <filesystem>

namespace spmode {

namespace {

constexpr const char* kLockName = ".spmode.lock";
constexpr std::size_t kMaxOwnerText = 512;  // of a lock file read back for a message

bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}

bool is_run_file(const std::string& name) {
  const std::string base = ends_with(name, ".tmp") ? name.substr(0, name.size() - 4) : name;
  return snapshot_index(base) >= 0 || base == "last_good.h5" || base == "timeseries.csv";
}

std::string read_owner(int fd) {
  char buffer[kMaxOwnerText];
  const ssize_t n = ::pread(fd, buffer, sizeof buffer - 1, 0);
  if (n <= 0) return "another spmode run";
  std::string text(buffer, static_cast<std::size_t>(n));
  while (!text.empty() && (text.back() == '\n' || text.back() == '\0')) text.pop_back();
  std::replace(text.begin(), text.end(), '\n', ' ');
  return text;
}

std::string now_text() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buffer[32];
  std::strftime(buffer, sizeof buffer, "%Y-%m-%d %H:%M:%S UTC", &tm);
  return buffer;
}

}  // namespace

int snapshot_index(const std::string& name) {
  if (name.size() != 12 || name.rfind("snap_", 0) != 0 || name.substr(9) != ".h5") return -1;
  if (!std::all_of(name.begin() + 5, name.begin() + 9, [](unsigned char c) { return std::isdigit(c); }))
    return -1;
  return std::stoi(name.substr(5, 4));
}

std::vector<std::string> run_files_in(const std::string& dir) {
  std::vector<std::string> names;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(dir, ec)) {
    const std::string name = entry.path().filename().string();
    if (is_run_file(name)) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string describe_run_files(const std::vector<std::string>& names) {
  std::vector<std::string> snaps, others;
  for (const auto& n : names) (snapshot_index(n) >= 0 ? snaps : others).push_back(n);
  std::string s;
  if (snaps.size() == 1) s = snaps[0];
  else if (!snaps.empty())
    s = snaps.front() + " ... " + snaps.back() + " (" + std::to_string(snaps.size()) + " snapshots)";
  for (const auto& n : others) s += (s.empty() ? "" : ", ") + n;
  return s;
}

OutputFolder::OutputFolder(const std::string& dir, const std::string& owner) : dir_(dir) {
  std::error_code ec;
  if (!std::filesystem::exists(dir_, ec)) {
    created_dir_ = std::filesystem::create_directories(dir_, ec);
    if (ec)
      throw OutputFolderError("output folder " + dir_ + ": cannot create it: " + ec.message());
  } else if (!std::filesystem::is_directory(dir_, ec)) {
    throw OutputFolderError("output folder " + dir_ + ": exists and is not a directory");
  }
  const std::string path = lock_path();
  // Lock, then check that the locked file is still the one at `path`: a run that ends
  // removes its lock file, and one that opened it just before must not keep a lock on a
  // file nobody else can see.
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) {
      const std::string why = std::strerror(errno);
      if (created_dir_) std::filesystem::remove(dir_, ec);
      throw OutputFolderError("output folder " + dir_ + ": cannot create its lock file " + path +
                              ": " + why);
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      const std::string holder = read_owner(fd);
      ::close(fd);
      if (err == EWOULDBLOCK)
        throw OutputFolderError("output folder " + dir_ + " is in use by another run (" + holder +
                                "); wait for it to end or choose another --out");
      throw OutputFolderError("output folder " + dir_ + ": cannot lock " + path + ": " +
                              std::strerror(err));
    }
    struct stat held {}, named {};
    if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_ino == named.st_ino &&
        held.st_dev == named.st_dev) {
      fd_ = fd;
      break;
    }
    ::close(fd);  // removed or replaced meanwhile: take the new one
  }
  if (fd_ < 0) throw OutputFolderError("output folder " + dir_ + ": cannot hold its lock file " + path);
  char host[256] = "?";
  ::gethostname(host, sizeof host - 1);
  std::string text = "pid " + std::to_string(::getpid()) + " on " + host + " since " + now_text();
  if (!owner.empty()) text += ": " + owner.substr(0, 200);
  text += "\n";
  // Best effort: the lock is the flock, the text only names its holder.
  if (::ftruncate(fd_, 0) == 0) {
    const ssize_t written = ::pwrite(fd_, text.data(), text.size(), 0);
    (void)written;
  }
}

OutputFolder::~OutputFolder() {
  if (fd_ < 0) return;
  // Unlink while still holding the lock: a run waiting to open it re-checks the inode.
  ::unlink(lock_path().c_str());
  ::close(fd_);
  if (created_dir_) {
    std::error_code ec;
    if (std::filesystem::is_empty(dir_, ec) && !ec) std::filesystem::remove(dir_, ec);
  }
}

std::string OutputFolder::lock_path() const {
  return dir_ + (!dir_.empty() && dir_.back() == '/' ? "" : "/") + kLockName;
}

}  // namespace spmode
