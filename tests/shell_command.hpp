#pragma once
// Runs a shell command for a test and returns its exit status and output (stdout and
// stderr together). A sanitizer report in the output fails the test even where the test
// expects the command itself to fail (tools/sanitize.sh: UBSan, linked with ASan, reports
// on stderr only).
#include <doctest/doctest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>

namespace spmode_test {

struct Command {
  int status;          // exit status, -1 if the command ended by a signal
  std::string output;  // stdout and stderr
};

inline Command shell(const std::string& command) {
  Command c{0, ""};
  FILE* pipe = ::popen((command + " 2>&1").c_str(), "r");
  REQUIRE(pipe != nullptr);
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) c.output += buffer;
  const int rc = ::pclose(pipe);
  c.status = WIFEXITED(rc) ? WEXITSTATUS(rc) : -1;
  INFO(c.output);
  CHECK(c.output.find("runtime error:") == std::string::npos);
  CHECK(c.output.find("AddressSanitizer") == std::string::npos);
  CHECK(c.output.find("LeakSanitizer") == std::string::npos);
  return c;
}

}  // namespace spmode_test
