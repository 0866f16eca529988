#pragma once
// Running the `anatomirror` program (or any shell command) from a test and capturing what it
// printed: the end-to-end tests of tests/apps/.
#include <array>
#include <cstdio>
#include <string>
#include <sys/wait.h>

namespace anatomirror::test {

struct CommandResult {
  int exit_code = -1;
  std::string output;  // stdout and stderr
};

/// Runs `command` in a shell, stderr folded into stdout.
inline CommandResult run_shell(const std::string& command) {
  CommandResult r;
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf{};
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.output.append(buf.data(), n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128;
  return r;
}

/// Runs the anatomirror program (ANATOMIRROR_BINARY, injected by CMake) with `args`.
inline CommandResult run(const std::string& args) { return run_shell(std::string(ANATOMIRROR_BINARY) + " " + args); }

}  // namespace anatomirror::test
