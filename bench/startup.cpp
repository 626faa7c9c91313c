// Start-up and I/O benchmark (issue 13 item 5): the main job end to end, `chainshift retarget
// cmu_01_01.bvh RobotExpressive.glb -o OUT.glb`, as a fresh process each run, beside the retarget
// step alone (the command's own `retarget_ms`, printed with --json), as a ratio, with the process's
// page faults and peak memory.
//
//   startup [DATA_DIR] [--exe CHAINSHIFT] [--runs N] [--device cpu|gpu|auto]... [--json]
//
// Each device (default: cpu, then auto, the README's first command) is run once to warm the file
// cache, then N times (default 9); the figures are the medians: wall time from spawn to exit,
// retarget_ms, their ratio (issue 13's target: at most 3), minor and major page faults and the
// maximum resident set size (wait4's rusage of the child).
#include <fcntl.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

extern char** environ;

namespace fs = std::filesystem;

namespace {

struct Run {
  double wall_ms = 0.0, retarget_ms = 0.0;
  long minor_faults = 0, major_faults = 0, max_rss_kib = 0;
  std::string device;
};

// One `chainshift retarget ... --json` with stdout to a file; throws unless it exits with 0.
Run run_once(const std::string& exe, const std::string& data, const std::string& device, const fs::path& work) {
  const std::string out = (work / "out.glb").string(), json = (work / "stdout.json").string();
  std::vector<std::string> args = {exe, "retarget", data + "/cmu_01_01.bvh", data + "/RobotExpressive.glb", "-o", out,
                                    "--device", device, "--json"};
  std::vector<char*> argv;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, json.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  pid_t pid = 0;
  const auto start = std::chrono::steady_clock::now();
  const int spawned = posix_spawn(&pid, exe.c_str(), &actions, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (spawned != 0) throw std::runtime_error(exe + ": cannot start it");
  int status = 0;
  rusage usage{};
  if (::wait4(pid, &status, 0, &usage) != pid) throw std::runtime_error(exe + ": wait4 failed");
  Run r;
  r.wall_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error(exe + " retarget --device " + device + " failed");
  r.minor_faults = usage.ru_minflt;
  r.major_faults = usage.ru_majflt;
  r.max_rss_kib = usage.ru_maxrss;
  std::ifstream in(json);
  std::stringstream text;
  text << in.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(text.str());
  r.retarget_ms = j.at("retarget_ms").get<double>();
  r.device = j.at("device").get<std::string>();
  return r;
}

template <class T>
T median(std::vector<T> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = CHAINSHIFT_BENCH_DATA_DIR, exe = CHAINSHIFT_EXE;
  std::vector<std::string> devices;
  int runs = 9;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--exe" && i + 1 < argc) exe = argv[++i];
    else if (a == "--runs" && i + 1 < argc) runs = std::max(1, std::stoi(argv[++i]));
    else if (a == "--device" && i + 1 < argc) devices.push_back(argv[++i]);
    else if (a == "--json") json = true;
    else if (a == "--help" || a == "-h") {
      std::printf("usage: startup [DATA_DIR] [--exe CHAINSHIFT] [--runs N] [--device cpu|gpu|auto]... [--json]\n");
      return 0;
    } else data = a;
  }
  if (devices.empty()) devices = {"cpu", "auto"};
  const fs::path work = fs::temp_directory_path() / ("chainshift_startup_" + std::to_string(::getpid()));
  fs::create_directories(work);
  nlohmann::json report = nlohmann::json::array();
  int status = 0;
  try {
    if (!json)
      std::printf("%-6s %10s %12s %7s %12s %12s %10s  %s\n", "device", "end-to-end", "retarget ms", "ratio", "minor faults",
                  "major faults", "peak MiB", "device used");
    for (const std::string& device : devices) {
      run_once(exe, data, device, work);  // warm-up: the files in the page cache
      std::vector<double> wall, step, ratio;
      std::vector<long> minor, major, rss;
      std::string used;
      for (int k = 0; k < runs; ++k) {
        const Run r = run_once(exe, data, device, work);
        wall.push_back(r.wall_ms);
        step.push_back(r.retarget_ms);
        ratio.push_back(r.wall_ms / std::max(r.retarget_ms, 1e-3));
        minor.push_back(r.minor_faults);
        major.push_back(r.major_faults);
        rss.push_back(r.max_rss_kib);
        used = r.device;
      }
      const double w = median(wall), s = median(step), q = median(ratio);
      if (!json)
        std::printf("%-6s %7.1f ms %12.1f %6.2fx %12ld %12ld %10.1f  %s\n", device.c_str(), w, s, q, median(minor), median(major),
                    median(rss) / 1024.0, used.c_str());
      report.push_back({{"device", device}, {"device_used", used}, {"end_to_end_ms", w}, {"retarget_ms", s},
                        {"ratio", q}, {"minor_faults", median(minor)}, {"major_faults", median(major)},
                        {"max_rss_mib", median(rss) / 1024.0}});
    }
    if (json) std::printf("%s\n", nlohmann::json{{"exe", exe}, {"runs", runs}, {"devices", report}}.dump(2).c_str());
  } catch (const std::exception& e) {
    std::fprintf(stderr, "startup: %s\n", e.what());
    status = 1;
  }
  std::error_code ec;
  fs::remove_all(work, ec);
  return status;
}
