// Runs the chainshift executable as a user would (no shell, stdout and stderr captured), for the
// CLI test files. CHAINSHIFT_EXE is the built binary (set by CMake).
#pragma once

#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <sstream>
#include <string>
#include <vector>

#include "../test_files.h"

extern char** environ;

namespace chainshift::testing {

struct RunResult {
  bool exited = false;  // false: killed by a signal (a crash)
  int code = -1;        // exit status when exited
  int signal = 0;
  std::string out, err;

  std::string describe() const {
    std::ostringstream s;
    if (exited)
      s << "exit code " << code;
    else
      s << "killed by signal " << signal;
    s << "\n--- stdout ---\n" << out.substr(0, 3000) << "\n--- stderr ---\n" << err.substr(0, 3000);
    return s.str();
  }
  // A sanitizer report also counts as a crash: ASan and UBSan exit with code 1 by default.
  bool sanitizer_report() const {
    return err.find("Sanitizer") != std::string::npos || err.find("runtime error:") != std::string::npos;
  }
  bool succeeded() const { return exited && code == 0 && !sanitizer_report(); }
  // A clean user-facing failure: exit code 1, no crash, no sanitizer report.
  bool failed_cleanly() const { return exited && code == 1 && !sanitizer_report(); }
};

// The lines of a program's output.
inline std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> lines;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) lines.push_back(line);
  return lines;
}

inline RunResult run_chainshift(const std::vector<std::string>& args) {
  static int counter = 0;
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string stem = "chainshift_run_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
  const std::string out_path = (dir / (stem + ".out")).string();
  const std::string err_path = (dir / (stem + ".err")).string();

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<std::string> argv_strings = {CHAINSHIFT_EXE};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);

  RunResult r;
  pid_t pid = 0;
  const int spawn_error = posix_spawn(&pid, CHAINSHIFT_EXE, &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawn_error != 0) {
    r.err = "posix_spawn failed: " + std::to_string(spawn_error);
    return r;
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0) {
  }
  if (WIFEXITED(status)) {
    r.exited = true;
    r.code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
  }
  r.out = read_all(out_path);
  r.err = read_all(err_path);
  std::filesystem::remove(out_path);
  std::filesystem::remove(err_path);
  return r;
}

}  // namespace chainshift::testing
