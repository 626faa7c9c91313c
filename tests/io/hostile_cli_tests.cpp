// Hostile input through the command (issue 15): --allow-outside-uris and --limits on every command
// that reads characters, inspect's output on deep trees, clip names that try to leave the output
// folder, byte-identical bake outputs whatever --jobs is, and a bake onto a full disk. The inputs
// are made at test time.
#include <gtest/gtest.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <set>
#include <string>

#include <nlohmann/json.hpp>

#include "../cli/run_chainshift.h"
#include "../test_util.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::data_path;
using testing::read_all;
using testing::run_chainshift;
using testing::RunResult;
using testing::TempDir;
using testing::write_all;

// CesiumMan in `dir`/m, with its .bin and .jpg in `dir`/shared, referenced as ../shared/...
std::string cesium_outside(const fs::path& dir) {
  fs::create_directories(dir / "m");
  fs::create_directories(dir / "shared");
  for (const char* name : {"CesiumMan_data.bin", "CesiumMan_img0.jpg"})
    fs::copy_file(data_path(std::string("cesiumman/") + name), dir / "shared" / name);
  json doc = json::parse(read_all(data_path("cesiumman/CesiumMan.gltf")));
  doc["buffers"][0]["uri"] = "../shared/CesiumMan_data.bin";
  doc["images"][0]["uri"] = "../shared/CesiumMan_img0.jpg";
  const fs::path path = dir / "m" / "CesiumMan.gltf";
  write_all(path, doc.dump());
  return path.string();
}

std::set<std::string> tree(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& e : fs::recursive_directory_iterator(folder)) names.insert(fs::relative(e.path(), folder).string());
  return names;
}

TEST(HostileCli, OutsideUrisAreRefusedUnlessEveryCommandIsToldToAllowThem) {
  TempDir dir;
  const std::string model = cesium_outside(dir.path);
  const std::string walk = data_path("cesiumman_walk.bvh");
  const std::string out = dir.file("out");
  fs::create_directories(out);
  const std::vector<std::vector<std::string>> commands = {
      {"inspect", model},
      {"match", walk, model},
      {"retarget", walk, model, "-o", dir.file("out/walk_on_man.glb"), "--device", "cpu"},
      {"bake", "--source", walk, "--target", model, "--out", out, "--device", "cpu"},
  };
  for (std::vector<std::string> args : commands) {
    SCOPED_TRACE(args[0]);
    const RunResult refused = run_chainshift(args);
    EXPECT_TRUE(refused.failed_cleanly()) << refused.describe();
    EXPECT_NE((refused.out + refused.err).find(model + ": buffer 0: uri '../shared/CesiumMan_data.bin' resolves outside"),
              std::string::npos)
        << refused.describe();
    args.insert(args.begin() + 1, "--allow-outside-uris");
    const RunResult allowed = run_chainshift(args);
    EXPECT_TRUE(allowed.succeeded()) << allowed.describe();
  }
  // The retargeted .glb embeds the outside image's bytes, as asked.
  EXPECT_TRUE(fs::exists(dir.path / "out" / "walk_on_man.glb"));
}

TEST(HostileCli, InspectIsQuickOnADeepBvhAndItsOutputStaysProportionalToTheJointCount) {
  TempDir dir;
  const auto deep_bvh = [](int levels) {
    std::string s = "HIERARCHY\nROOT j0\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n";
    for (int i = 1; i < levels; ++i) s += "JOINT j" + std::to_string(i) + "\n{\n OFFSET 0 1 0\n";
    s += "End Site\n{\n OFFSET 0 1 0\n}\n";
    for (int i = 1; i < levels; ++i) s += "}\n";
    return s + "}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0\n";
  };
  write_all(dir.file("deep.bvh"), deep_bvh(100'000));
  auto start = std::chrono::steady_clock::now();
  const RunResult refused = run_chainshift({"inspect", dir.file("deep.bvh")});
  double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("[hostile] inspect of a BVH 100,000 levels deep: exit %d in %.1f ms\n", refused.code, ms);
  EXPECT_TRUE(refused.failed_cleanly()) << refused.describe();
  EXPECT_NE(refused.err.find(dir.file("deep.bvh") + ": line "), std::string::npos) << refused.describe();
  EXPECT_NE(refused.err.find("LoadLimits::max_depth"), std::string::npos) << refused.describe();
#if defined(__SANITIZE_ADDRESS__)
  EXPECT_LT(ms, 30000.0);  // ASan and UBSan
#else
  EXPECT_LT(ms, 3000.0);
#endif

  // 1000 levels (the deepest allowed): indentation is capped, deeper lines say their depth.
  write_all(dir.file("deep1000.bvh"), deep_bvh(1000));
  start = std::chrono::steady_clock::now();
  const RunResult shown = run_chainshift({"inspect", dir.file("deep1000.bvh")});
  ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::printf("[hostile] inspect of a BVH 1000 levels deep: %zu bytes of output in %.1f ms\n", shown.out.size(), ms);
  ASSERT_TRUE(shown.succeeded()) << shown.describe();
  EXPECT_LT(shown.out.size(), 1001u * 120u) << "output not proportional to the joint count";
  EXPECT_NE(shown.out.find("[depth 999] j999\n"), std::string::npos);
  EXPECT_NE(shown.out.find("\n" + std::string(2 + 2 * 32, ' ') + "[depth 33] j33\n"), std::string::npos);
}

TEST(HostileCli, AClipNamedToEscapeTheOutputFolderIsWrittenInsideIt) {
  TempDir dir;
  fs::create_directories(dir.path / "in");
  for (const char* name : {"CesiumMan_data.bin", "CesiumMan_img0.jpg"})
    fs::copy_file(data_path(std::string("cesiumman/") + name), dir.path / "in" / name);
  json doc = json::parse(read_all(data_path("cesiumman/CesiumMan.gltf")));
  doc["animations"][0]["name"] = "../../evil";
  write_all(dir.path / "in" / "evil.gltf", doc.dump());
  std::set<std::string> before = tree(dir.path);
  for (const char* format : {"bvh", "glb", "gltf"}) {
    SCOPED_TRACE(format);
    const std::string out = dir.file(std::string("a/b/out_") + format);
    const RunResult r = run_chainshift({"bake", "--source", dir.file("in/evil.gltf"), "--target",
                                        data_path("cesiumman/CesiumMan.gltf"), "--out", out, "--format", format,
                                        "--device", "cpu"});
    ASSERT_TRUE(r.succeeded()) << r.describe();
    // Everything new lies inside the output folder.
    for (const std::string& name : tree(dir.path)) {
      if (before.count(name)) continue;
      EXPECT_TRUE(name.rfind(std::string("a/b/out_") + format, 0) == 0 || name == "a" || name == "a/b") << name;
    }
    EXPECT_FALSE(fs::exists(dir.path / "evil.bvh"));
    EXPECT_FALSE(fs::exists(dir.path / "a" / "evil.bvh"));
    if (std::string(format) == "bvh") {
      const std::set<std::string> files = tree(out);
      ASSERT_EQ(files.size(), 1u);
      EXPECT_EQ(files.begin()->find('/'), std::string::npos) << *files.begin();
      EXPECT_NE(files.begin()->find("evil"), std::string::npos) << *files.begin();
    }
    before = tree(dir.path);
  }
}

TEST(HostileCli, BakeOutputsAreByteIdenticalAcrossRunsAndJobCounts) {
  TempDir dir;
  std::map<std::string, std::map<std::string, std::string>> runs;  // run -> file -> bytes
  for (const std::string format : {"glb", "gltf", "bvh"})
    for (const std::string jobs : {"1", "2", "2"}) {
      const std::string name = format + "_jobs" + jobs + "_" + std::to_string(runs.size());
      const std::string out = dir.file(name);
      const RunResult r = run_chainshift({"bake", "--source", data_path("cesiumman_walk.bvh"), data_path("fox_run.bvh"),
                                          data_path("Fox.glb"), "--target", data_path("cesiumman/CesiumMan.gltf"),
                                          data_path("RobotExpressive.glb"), "--out", out, "--jobs", jobs, "--format", format,
                                          "--device", "cpu", "--json", dir.file(name + ".json")});
      ASSERT_TRUE(r.succeeded()) << r.describe();
      for (const auto& e : fs::directory_iterator(out)) runs[format + "|" + name][e.path().filename().string()] = read_all(e.path());
    }
  ASSERT_EQ(runs.size(), 9u);
  std::map<std::string, std::string> first_of_format;
  for (const auto& [key, files] : runs) {
    const std::string format = key.substr(0, key.find('|'));
    EXPECT_GE(files.size(), 6u) << key;
    if (!first_of_format.count(format)) {
      first_of_format[format] = key;
      continue;
    }
    const auto& reference = runs[first_of_format[format]];
    ASSERT_EQ(files.size(), reference.size()) << key;
    for (const auto& [file, bytes] : files) {
      ASSERT_TRUE(reference.count(file)) << key << ": " << file;
      EXPECT_TRUE(bytes == reference.at(file)) << key << ": " << file << " differs from " << first_of_format[format];
    }
  }
}

TEST(HostileCli, EveryLimitIsSettableFromTheCommandLine) {
  TempDir dir;
  const std::string walk = data_path("cesiumman_walk.bvh");  // 48 frames over 1.6 s, 19 joints + End Sites
  const std::string man = data_path("cesiumman/CesiumMan.gltf");
  // Each limit lowered under the file's own figures: a clean refusal naming the limit.
  const std::vector<std::pair<std::string, std::string>> lowered = {
      {"file_bytes=1K", "max_file_bytes"}, {"joints=10", "max_joints"},       {"depth=3", "max_depth"},
      {"frames=10", "max_frames"},         {"channels=20", "max_channels"},   {"duration_s=0.5", "max_duration_s"}};
  for (const auto& [setting, limit] : lowered) {
    const RunResult r = run_chainshift({"inspect", walk, "--limits", setting});
    EXPECT_TRUE(r.failed_cleanly()) << setting << ": " << r.describe();
    EXPECT_NE(r.err.find(walk + ": "), std::string::npos) << r.describe();
    EXPECT_NE(r.err.find("LoadLimits::" + limit), std::string::npos) << setting << ": " << r.describe();
  }
  for (const auto& [setting, limit] : std::vector<std::pair<std::string, std::string>>{
           {"buffer_bytes=1000", "max_buffer_bytes"}, {"total_keys=1000", "max_total_keys"}}) {
    const RunResult r = run_chainshift({"inspect", man, "--limits", setting});
    EXPECT_TRUE(r.failed_cleanly()) << setting << ": " << r.describe();
    EXPECT_NE(r.err.find("LoadLimits::" + limit), std::string::npos) << setting << ": " << r.describe();
  }
  // Several at once, at the file's own figures: it loads; on every command that reads files.
  const std::string exact = "joints=24,frames=48,depth=1000,file_bytes=" + std::to_string(fs::file_size(walk));
  EXPECT_TRUE(run_chainshift({"inspect", walk, "--limits", exact}).succeeded());
  const RunResult matched = run_chainshift({"match", walk, man, "--limits", "frames=10"});
  EXPECT_TRUE(matched.failed_cleanly()) << matched.describe();
  const RunResult baked = run_chainshift({"bake", "--source", walk, "--target", man, "--out", dir.file("out"), "--device",
                                          "cpu", "--limits", "joints=10"});
  EXPECT_TRUE(baked.failed_cleanly()) << baked.describe();
  EXPECT_NE(baked.err.find("LoadLimits::max_joints"), std::string::npos) << baked.describe();
  // The JSON readers (settings, mapping, armature) take max_file_bytes too.
  write_all(dir.file("settings.json"), R"({"defaults": {"ik": "off"}})" + std::string(1 << 20, ' '));
  const RunResult settings = run_chainshift({"retarget", walk, man, "-o", dir.file("w.glb"), "--device", "cpu", "--settings",
                                             dir.file("settings.json"), "--limits", "file_bytes=1M"});
  EXPECT_TRUE(settings.failed_cleanly()) << settings.describe();
  EXPECT_NE(settings.err.find(dir.file("settings.json") + ": the file size in bytes is " + std::to_string((1 << 20) + 27) +
                              ", over the limit of 1048576 (LoadLimits::max_file_bytes)"),
            std::string::npos)
      << settings.describe();
  EXPECT_FALSE(fs::exists(dir.file("w.glb")));
  // A raised limit lets a file through that the default refuses (a BVH 2000 levels deep).
  std::string deep = "HIERARCHY\nROOT j0\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Xrotation Yrotation\n";
  for (int i = 1; i < 2000; ++i) deep += "JOINT j" + std::to_string(i) + "\n{\n OFFSET 0 1 0\n";
  deep += "End Site\n{\n OFFSET 0 1 0\n}\n";
  for (int i = 1; i < 2000; ++i) deep += "}\n";
  write_all(dir.file("deep.bvh"), deep + "}\nMOTION\nFrames: 1\nFrame Time: 0.0333\n0 0 0\n");
  EXPECT_TRUE(run_chainshift({"inspect", dir.file("deep.bvh")}).failed_cleanly());
  const RunResult raised = run_chainshift({"inspect", dir.file("deep.bvh"), "--limits", "depth=5000"});
  EXPECT_TRUE(raised.succeeded()) << raised.describe();
  // Bad keys and values are usage errors naming --limits; --help prints the defaults.
  for (const std::string bad : {"jionts=10", "joints=0", "joints=-1", "joints=ten", "file_bytes=1T", "frames", "duration_s=0",
                                "duration_s=nan", "joints=99999999999999999999999"}) {
    const RunResult r = run_chainshift({"inspect", walk, "--limits", bad});
    EXPECT_TRUE(r.exited && r.code == 2) << bad << ": " << r.describe();
    EXPECT_NE(r.err.find("--limits"), std::string::npos) << bad << ": " << r.describe();
  }
  const RunResult help = run_chainshift({"inspect", "--help"});
  EXPECT_NE(help.out.find("file_bytes=1G,buffer_bytes=1G,data_uri_bytes=256M,joints=65536,depth=1000,frames=2000000,"
                          "channels=100000,duration_s=86400,total_keys=50000000"),
            std::string::npos)
      << help.out;
}

TEST(HostileCli, BakeOntoAFullDiskFailsItsJobsAndLeavesNoPartialFile) {
  TempDir dir;
  const std::string small = dir.file("small");
  const testing::SmallDisk disk(small, "256k");
  if (!disk.mounted()) GTEST_SKIP() << disk.why();
  // Each output is CesiumMan with its 247 kB buffer and 205 kB image: over the 256 kB disk.
  const std::string report = dir.file("report.json");
  const RunResult r = run_chainshift({"bake", "--source", data_path("cesiumman_walk.bvh"), data_path("fox_run.bvh"), "--target",
                                      data_path("cesiumman/CesiumMan.gltf"), "--out", small, "--jobs", "1", "--device", "cpu",
                                      "--json", report});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("chainshift: job 0 failed: " + small + "/cesiumman_walk__CesiumMan.glb"), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find("chainshift: job 1 failed: " + small + "/fox_run__CesiumMan.glb"), std::string::npos) << r.describe();
  EXPECT_TRUE(fs::is_empty(small)) << "a partial or temporary file is left";
  const json j = json::parse(read_all(report));
  EXPECT_EQ(j["failed"], 2) << j.dump(2);
  for (const json& job : j["jobs"]) EXPECT_TRUE(job["output"].is_null()) << job.dump();
}

}  // namespace
}  // namespace chainshift
