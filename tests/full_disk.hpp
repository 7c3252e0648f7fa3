#pragma once
// A full disk for tests: a directory on a tmpfs of a few KiB (mounted when the tests run
// as root, as CI does), or, where mounting is not allowed, a file-size limit
// (RLIMIT_FSIZE, with SIGXFSZ ignored: writes past it fail with EFBIG; it limits each
// file, not their sum, so a test gives the per-file size it needs) set in a child process. Either way the code under test meets a write() that fails part-way, in a
// child process, so the parent can check that it ended cleanly (exit status, no signal).
#include <signal.h>
#include <sys/mount.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>

#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

namespace spmode_test {

class FullDisk {
 public:
  FullDisk(const std::string& name, std::size_t bytes, std::size_t file_limit = 0)
      : limit_(file_limit > 0 ? file_limit : bytes) {
    dir_ = std::filesystem::temp_directory_path() / ("spmode_full_disk_" + std::to_string(::getpid()) + "_" + name);
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    const std::string options = "size=" + std::to_string(bytes);
    mounted_ = ::mount("tmpfs", dir_.c_str(), "tmpfs", 0, options.c_str()) == 0;
    if (!mounted_) mount_error_ = errno;
  }
  ~FullDisk() {
    if (mounted_) ::umount2(dir_.c_str(), MNT_DETACH);
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  FullDisk(const FullDisk&) = delete;
  FullDisk& operator=(const FullDisk&) = delete;

  const std::filesystem::path& dir() const { return dir_; }
  bool mounted() const { return mounted_; }
  int mount_error() const { return mount_error_; }  // errno of the failed mount, else 0

  // Runs f in a child process on the full disk; returns the child's wait status. Without
  // the mount, the child's files are limited to the disk's size instead (EFBIG).
  int run_in_child(const std::function<int()>& f) const {
    std::fflush(nullptr);
    const pid_t child = ::fork();
    if (child == 0) {
      if (!mounted_) {
        ::signal(SIGXFSZ, SIG_IGN);
        const rlimit limit{static_cast<rlim_t>(limit_), static_cast<rlim_t>(limit_)};
        ::setrlimit(RLIMIT_FSIZE, &limit);
      }
      const int rc = f();
      std::fflush(nullptr);
      std::exit(rc);  // a normal exit: atexit handlers (HDF5's among them) run
    }
    int status = -1;
    if (child > 0) ::waitpid(child, &status, 0);
    return status;
  }

 private:
  std::filesystem::path dir_;
  std::size_t limit_;
  bool mounted_ = false;
  int mount_error_ = 0;
};

}  // namespace spmode_test
