// Runs the chainshift executable as a user would (no shell, stdout and stderr captured), for the
// CLI test files. CHAINSHIFT_EXE is the built binary (set by CMake).
#pragma once

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cstdlib>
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

// A chainshift process started by spawn_chainshift, running until wait_chainshift.
struct Spawned {
  pid_t pid = -1;  // -1: the spawn failed (error says why)
  std::string out_path, err_path, error;
};

// Starts chainshift with `args`, stdout and stderr going to files, SIGINT and SIGTERM at their
// default actions (a test run from a script's background job inherits them ignored).
inline Spawned spawn_chainshift(const std::vector<std::string>& args) {
  static int counter = 0;
  const std::filesystem::path dir = std::filesystem::temp_directory_path();
  const std::string stem = "chainshift_run_" + std::to_string(::getpid()) + "_" + std::to_string(counter++);
  Spawned s;
  s.out_path = (dir / (stem + ".out")).string();
  s.err_path = (dir / (stem + ".err")).string();

  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, STDOUT_FILENO, s.out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_addopen(&actions, STDERR_FILENO, s.err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawnattr_t attributes;
  posix_spawnattr_init(&attributes);
  sigset_t defaults;
  sigemptyset(&defaults);
  sigaddset(&defaults, SIGINT);
  sigaddset(&defaults, SIGTERM);
  posix_spawnattr_setsigdefault(&attributes, &defaults);
  posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETSIGDEF);
  std::vector<std::string> argv_strings = {CHAINSHIFT_EXE};
  argv_strings.insert(argv_strings.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (std::string& a : argv_strings) argv.push_back(a.data());
  argv.push_back(nullptr);

  pid_t pid = 0;
  const int spawn_error = posix_spawn(&pid, CHAINSHIFT_EXE, &actions, &attributes, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  posix_spawnattr_destroy(&attributes);
  if (spawn_error != 0) {
    s.error = "posix_spawn failed: " + std::to_string(spawn_error);
    return s;
  }
  s.pid = pid;
  return s;
}

// Waits for the process to end; its exit status and output.
inline RunResult wait_chainshift(const Spawned& s) {
  RunResult r;
  if (s.pid < 0) {
    r.err = s.error;
    return r;
  }
  int status = 0;
  while (waitpid(s.pid, &status, 0) < 0) {
  }
  if (WIFEXITED(status)) {
    r.exited = true;
    r.code = WEXITSTATUS(status);
  } else if (WIFSIGNALED(status)) {
    r.signal = WTERMSIG(status);
  }
  r.out = read_all(s.out_path);
  r.err = read_all(s.err_path);
  std::filesystem::remove(s.out_path);
  std::filesystem::remove(s.err_path);
  return r;
}

inline RunResult run_chainshift(const std::vector<std::string>& args) { return wait_chainshift(spawn_chainshift(args)); }

// True when a Vulkan device can run `--device gpu` (CesiumMan's walk retargeted onto CesiumMan,
// written to `scratch_output`); under CI=true its absence fails the calling test, elsewhere the
// command must have failed cleanly, naming `--device gpu` (the caller then skips).
inline bool gpu_available(const std::string& scratch_output) {
  const std::string data = CHAINSHIFT_TEST_DATA_DIR;
  const RunResult r = run_chainshift({"retarget", data + "/cesiumman_walk.bvh", data + "/cesiumman/CesiumMan.gltf", "-o",
                                      scratch_output, "--device", "gpu"});
  if (r.succeeded()) return true;
  const char* ci = std::getenv("CI");
  if (ci && std::string(ci) == "true") {
    ADD_FAILURE() << "CI=true and `--device gpu` failed:\n" << r.describe();
  } else {
    EXPECT_TRUE(r.failed_cleanly()) << r.describe();
    EXPECT_NE(r.err.find("--device gpu"), std::string::npos) << r.err;
  }
  return false;
}

}  // namespace chainshift::testing
