// `chainshift bake` stopped by SIGINT or SIGTERM (issue 15): the command is started on a batch of
// jobs, signalled once its first output appears, and must then keep every finished output and its
// report, leave no partial or temporary file, name the jobs that did not run and exit with
// 128 + the signal's number.
#include <signal.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#include "run_chainshift.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::read_all;
using testing::RunResult;
using testing::Spawned;
using testing::TempDir;

std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

// Names in `folder`, hidden ones (temporary files and folders start with '.') included.
std::set<std::string> names_in(const fs::path& folder) {
  std::set<std::string> names;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(folder, ec)) names.insert(e.path().filename().string());
  return names;
}

bool has_finished_output(const fs::path& folder) {
  for (const std::string& name : names_in(folder))
    if (name[0] != '.') return true;
  return false;
}

// On the CPU: twelve jobs of the 2752-frame CMU clip onto CesiumMan, one at a time: the signal comes
// long before the last one (each takes 0.1-1 s here). On the GPU (`--device gpu`; lavapipe in CI):
// jobs go to the device in groups of 64, and a group whose clips are retargeted is written whole, so
// 80 jobs of CesiumMan's 48-frame walk: the signal comes while the first group is written (about
// 5 s for all 80 here), and the second group must not run.
void interrupt_a_bake(int signal_number, const std::string& device) {
  const std::string name = signal_number == SIGINT ? "SIGINT" : "SIGTERM";
  TempDir dir;
  if (device == "gpu" && !testing::gpu_available(dir.file("probe.glb")))
    GTEST_SKIP() << "no Vulkan device (CI=true makes this a failure)";
  const bool gpu = device == "gpu";
  const int kJobs = gpu ? 80 : 12;
  const std::string clip = gpu ? "cesiumman_walk.bvh" : "cmu_01_01.bvh";
  fs::create_directories(dir.path / "sources");
  for (int k = 0; k < kJobs; ++k)
    fs::copy_file(data_path(clip), dir.path / "sources" / ("take" + std::to_string(k / 10) + std::to_string(k % 10) + ".bvh"));
  const fs::path out = dir.path / "out";
  const std::string report = dir.file("report.json");
  const Spawned bake = testing::spawn_chainshift({"bake", "--source", (dir.path / "sources").string(), "--target",
                                                  data_path("cesiumman/CesiumMan.gltf"), "--out", out.string(), "--json",
                                                  report, "--jobs", "1", "--device", device});
  ASSERT_GT(bake.pid, 0) << bake.error;
  const auto start = std::chrono::steady_clock::now();
  while (!has_finished_output(out) && std::chrono::steady_clock::now() - start < std::chrono::seconds(120))
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  const double first_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(::kill(bake.pid, signal_number), 0);
  const RunResult r = testing::wait_chainshift(bake);
  std::printf("[interrupt] %s (--device %s) after the first output (%.0f ms): %s", name.c_str(), device.c_str(), first_ms,
              r.err.c_str());

  ASSERT_TRUE(r.exited) << r.describe();
  EXPECT_EQ(r.code, 128 + signal_number) << r.describe();
  EXPECT_FALSE(r.sanitizer_report()) << r.describe();
  EXPECT_NE(r.err.find("chainshift: bake interrupted by " + name + ": job"), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find("did not run"), std::string::npos) << r.describe();
  EXPECT_NE(r.out.find("not run (interrupted by " + name + ")"), std::string::npos) << r.describe();

  // The report lists every job: the finished ones with their outputs, the others as not run.
  ASSERT_TRUE(fs::exists(report)) << r.describe();
  const json j = json::parse(read_all(report));
  ASSERT_EQ(j["jobs"].size(), static_cast<size_t>(kJobs)) << j.dump(2);
  EXPECT_EQ(j["interrupted"], name);
  std::set<std::string> reported;
  std::vector<int> not_run;
  for (const json& job : j["jobs"]) {
    if (job["ran"].get<bool>()) {
      EXPECT_TRUE(job["ok"].get<bool>()) << job.dump();
      ASSERT_TRUE(job["output"].is_string()) << job.dump();
      reported.insert(fs::path(job["output"].get<std::string>()).filename().string());
      // A finished output is whole: it reads back with its new clip.
      const RunResult inspected = testing::run_chainshift({"inspect", job["output"].get<std::string>(), "--json"});
      EXPECT_TRUE(inspected.succeeded()) << inspected.describe();
    } else {
      EXPECT_FALSE(job["ok"].get<bool>()) << job.dump();
      EXPECT_TRUE(job["output"].is_null()) << job.dump();
      EXPECT_NE(job["error"].get<std::string>().find("interrupted by " + name), std::string::npos) << job.dump();
      not_run.push_back(job["index"].get<int>());
    }
  }
  EXPECT_GE(reported.size(), 1u);
  ASSERT_GE(not_run.size(), 1u) << "every job finished before the signal: " << r.describe();
  if (gpu) {  // the first group of 64 is written whole, the second is not run
    EXPECT_EQ(reported.size(), 64u) << r.describe();
    EXPECT_EQ(not_run.size(), static_cast<size_t>(kJobs - 64)) << r.describe();
  }
  EXPECT_EQ(j["not_run"].get<std::vector<int>>(), not_run);
  EXPECT_EQ(j["succeeded"].get<size_t>() + j["failed"].get<size_t>() + not_run.size(), static_cast<size_t>(kJobs));
  // The not-run jobs are named on stderr (the last one at least, as a number or a range's end).
  EXPECT_NE(r.err.find(std::to_string(not_run.back()) + " did not run"), std::string::npos) << r.describe();
  // The output folder holds exactly the finished outputs: no partial, no temporary file or folder.
  EXPECT_EQ(names_in(out), reported);
}

TEST(CliBakeInterrupt, SigintKeepsFinishedOutputsAndTheReportAndListsTheJobsNotRun) { interrupt_a_bake(SIGINT, "cpu"); }

TEST(CliBakeInterrupt, SigtermKeepsFinishedOutputsAndTheReportAndListsTheJobsNotRun) { interrupt_a_bake(SIGTERM, "cpu"); }

TEST(CliBakeInterrupt, GpuSigintKeepsFinishedOutputsAndTheReportAndListsTheJobsNotRun) { interrupt_a_bake(SIGINT, "gpu"); }

TEST(CliBakeInterrupt, GpuSigtermKeepsFinishedOutputsAndTheReportAndListsTheJobsNotRun) { interrupt_a_bake(SIGTERM, "gpu"); }

}  // namespace
}  // namespace chainshift
