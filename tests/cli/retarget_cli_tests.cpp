// `chainshift retarget` and `chainshift bake`, run as a user would: outputs re-read with
// `inspect --json`, hand-edited mappings, settings files, bad input (exit 1, a message naming the
// file, no output left behind), bake reports, shards and failing jobs.
#include <unistd.h>

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "run_chainshift.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

using testing::TempDir;

using testing::read_all;
using testing::gpu_available;
using testing::run_chainshift;
using testing::RunResult;
using testing::write_all;

json parse_json(const std::string& text, const std::string& what) {
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    ADD_FAILURE() << what << " is not JSON: " << e.what() << "\n" << text.substr(0, 2000);
    return json::object();
  }
}

json inspect_json(const std::string& file) {
  const RunResult r = run_chainshift({"inspect", file, "--json"});
  EXPECT_TRUE(r.succeeded()) << r.describe();
  return parse_json(r.out, "inspect --json of " + file);
}

// The clip of `inspect --json` named `name`, or null.
json find_clip(const json& inspected, const std::string& name) {
  for (const auto& c : inspected.value("clips", json::array()))
    if (c.value("name", "") == name) return c;
  return nullptr;
}

// Every file in `dir` (names only).
std::set<std::string> files_in(const fs::path& dir) {
  std::set<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.insert(e.path().filename().string());
  return names;
}

const std::string kCmu = data_path("cmu_01_01.bvh");
const std::string kCesiumMan = data_path("cesiumman/CesiumMan.gltf");
const std::string kRigify = data_path("rigify_human.glb");
const std::string kWalk = data_path("cesiumman_walk.bvh");
const std::string kFox = data_path("fox_run.bvh");
const std::string kKayKit = data_path("KayKit_Rig_Medium_MovementBasic.glb");

// ---- retarget ----

TEST(CliRetarget, CmuOntoCesiumManGlbKeepsTheOriginalClipAndAddsOne) {
  TempDir dir;
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", out});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_TRUE(fs::exists(out));
  EXPECT_NE(r.out.find("cmu_01_01"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("2752"), std::string::npos) << r.out;

  const json original = inspect_json(kCesiumMan);
  const json baked = inspect_json(out);
  ASSERT_EQ(baked["clips"].size(), original["clips"].size() + 1) << baked["clips"].dump();
  for (const auto& c : original["clips"]) {
    const json kept = find_clip(baked, c["name"]);
    ASSERT_FALSE(kept.is_null()) << "original clip " << c["name"] << " lost";
    EXPECT_EQ(kept["frames"], c["frames"]);
  }
  const json added = find_clip(baked, "cmu_01_01");
  ASSERT_FALSE(added.is_null()) << baked["clips"].dump();
  EXPECT_EQ(added["frames"], 2752);
  EXPECT_NEAR(added["duration"].get<double>(), 2751.0 / 120.0, 1e-3);
  // The target's skeleton is the output's skeleton.
  EXPECT_EQ(baked["joints"].size(), original["joints"].size());
  EXPECT_EQ(baked["root"], original["root"]);
}

TEST(CliRetarget, JsonReport) {
  TempDir dir;
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const json j = parse_json(r.out, "retarget --json");
  EXPECT_EQ(j["source"], kWalk);
  EXPECT_EQ(j["target"], kCesiumMan);
  EXPECT_EQ(j["output"], out);
  ASSERT_TRUE(j["mapping"].is_array());
  EXPECT_EQ(j["mapping"].size(), inspect_json(kCesiumMan)["chains"].size());
  for (const auto& p : j["mapping"]) {
    EXPECT_TRUE(p["target_chain"].is_string()) << p.dump();
    EXPECT_TRUE(p["source_chain"].is_string() || p["source_chain"].is_null()) << p.dump();
    EXPECT_TRUE(p["score"].is_number()) << p.dump();
    EXPECT_TRUE(p["confidence"].is_number()) << p.dump();
  }
  ASSERT_EQ(j["clips"].size(), 1u);
  EXPECT_EQ(j["clips"][0]["name"], "cesiumman_walk");
  EXPECT_EQ(j["clips"][0]["frames"], 48);
  // The source's foot contacts: CesiumMan's two-second walk steps on both feet.
  std::set<std::string> feet;
  for (const auto& c : j["clips"][0]["contacts"]) {
    EXPECT_LE(c["first"].get<int>(), c["last"].get<int>()) << c.dump();
    EXPECT_LT(c["last"].get<int>(), 48) << c.dump();
    feet.insert(c["foot"].get<std::string>());
  }
  EXPECT_GE(feet.size(), 2u) << j["clips"][0].dump();
  EXPECT_GE(j["retarget_ms"].get<double>(), 0.0);
  EXPECT_TRUE(j["device"].is_string()) << j.dump();
  EXPECT_TRUE(j["notes"].is_array());
}

TEST(CliRetarget, OntoBvhOutput) {
  TempDir dir;
  const std::string out = dir.file("out.bvh");
  const RunResult r = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", out});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_TRUE(fs::exists(out));
  const json baked = inspect_json(out);
  EXPECT_EQ(baked["format"], "bvh");
  ASSERT_EQ(baked["clips"].size(), 1u);
  EXPECT_EQ(baked["clips"][0]["frames"], 2752);
  EXPECT_NEAR(baked["clips"][0]["fps"].get<double>(), 120.0, 0.5);
  // The target skeleton's joints are all there (the BVH adds End Sites for leaves).
  const json target = inspect_json(kCesiumMan);
  std::set<std::string> names;
  for (const auto& jt : baked["joints"]) names.insert(jt["name"].get<std::string>());
  for (const auto& jt : target["joints"]) EXPECT_TRUE(names.count(jt["name"].get<std::string>())) << jt["name"];
}

TEST(CliRetarget, FpsResamples) {
  TempDir dir;
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", out, "--fps", "30", "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const json j = parse_json(r.out, "retarget --json");
  ASSERT_EQ(j["clips"].size(), 1u);
  const int frames = j["clips"][0]["frames"];
  EXPECT_NEAR(frames, 2751.0 / 4.0 + 1.0, 1.5);
  const json added = find_clip(inspect_json(out), "cmu_01_01");
  ASSERT_FALSE(added.is_null());
  EXPECT_EQ(added["frames"], frames);
  EXPECT_NEAR(added["fps"].get<double>(), 30.0, 0.1);
}

// `match` names the unmatched chains a matched chain pairs through (bridged_chains): rigify's
// torso chain goes with its neck chain onto the Trex's one spine chain.
TEST(CliMatch, ShowsTheChainsPairedThroughAsOne) {
  const RunResult m = run_chainshift({"match", data_path("quaternius/Trex.glb"), kRigify});
  ASSERT_TRUE(m.succeeded()) << m.describe();
  int bridged = 0;
  for (const std::string& line : testing::lines_of(m.out)) {
    if (line.find("as one chain") == std::string::npos) continue;
    ++bridged;
    EXPECT_EQ(line.rfind("spine.001 ", 0), 0u) << line;
    EXPECT_NE(line.find("(paired with spine.004's source, as one chain)"), std::string::npos) << line;
  }
  EXPECT_EQ(bridged, 1) << m.out;
}

TEST(CliRetarget, HandEditedMappingIsUsedAsIs) {
  TempDir dir;
  const std::string mapping = dir.file("mapping.json");
  const RunResult m = run_chainshift({"match", kWalk, kCesiumMan, "-o", mapping});
  ASSERT_TRUE(m.succeeded()) << m.describe();
  json doc = parse_json(read_all(mapping), "mapping");
  ASSERT_TRUE(doc["pairs"].is_array());
  ASSERT_GE(doc["pairs"].size(), 2u);
  // Unmatch the last target chain (never the root chain).
  json& pair = doc["pairs"][doc["pairs"].size() - 1];
  ASSERT_FALSE(pair["source_chain"].is_null());
  const std::string unmatched = pair["target_chain"];
  pair["source_chain"] = nullptr;
  write_all(mapping, doc.dump(2));

  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--mapping", mapping, "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_TRUE(fs::exists(out));
  const json j = parse_json(r.out, "retarget --json");
  bool seen = false;
  for (const auto& p : j["mapping"])
    if (p["target_chain"] == unmatched) {
      seen = true;
      EXPECT_TRUE(p["source_chain"].is_null()) << p.dump();
    }
  EXPECT_TRUE(seen) << j["mapping"].dump();
  EXPECT_FALSE(find_clip(inspect_json(out), "cesiumman_walk").is_null());
}

TEST(CliRetarget, BadMappingFailsNamingTheFile) {
  TempDir dir;
  const std::string mapping = dir.file("mapping.json");
  write_all(mapping, R"({"pairs":[{"target_chain":"no such chain","source_chain":null}]})");
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--mapping", mapping});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(mapping), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliRetarget, SettingsFileIsApplied) {
  TempDir dir;
  const json target = inspect_json(kCesiumMan);
  const std::string chain = target["chains"].back()["name"];
  const std::string settings = dir.file("s.json");
  write_all(settings, R"({"defaults":{"ik":"on","solver":"ccd"},"chains":{")" + chain +
                          R"(":{"ik":"off"}},"root_motion":{"in_place":true},"fps":24})");
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", out, "--settings", settings, "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const json j = parse_json(r.out, "retarget --json");
  ASSERT_EQ(j["clips"].size(), 1u);
  EXPECT_NEAR(j["clips"][0]["frames"].get<int>(), 2751.0 / 5.0 + 1.0, 1.5);  // fps 24 from the settings
  // --fps overrides the settings.
  const RunResult r2 = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", out, "--settings", settings, "--fps", "0", "--json"});
  ASSERT_TRUE(r2.succeeded()) << r2.describe();
  EXPECT_EQ(parse_json(r2.out, "retarget --json")["clips"][0]["frames"], 2752);
}

TEST(CliRetarget, SettingsWithAnUnknownKeyFailsAndWritesNothing) {
  TempDir dir;
  const std::string settings = dir.file("s.json");
  write_all(settings, R"({"defaults":{"ik":"on","bogus":1}})");
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--settings", settings});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(settings), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("defaults.bogus"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
  EXPECT_EQ(files_in(dir.path), std::set<std::string>{"s.json"});
}

TEST(CliRetarget, SettingsNamingAnUnknownTargetChainFail) {
  TempDir dir;
  const std::string settings = dir.file("s.json");
  write_all(settings, R"({"chains":{"tentacle.l":{"ik":"on"}}})");
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--settings", settings});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(settings), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unknown target chain 'tentacle.l'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliRetarget, ClipSelection) {
  TempDir dir;
  const std::string out = dir.file("out.glb");
  const json kaykit = inspect_json(kKayKit);
  ASSERT_GE(kaykit["clips"].size(), 2u);
  const std::string second = kaykit["clips"][1]["name"];

  RunResult r = run_chainshift({"retarget", kKayKit, kCesiumMan, "-o", out, "--clip", second, "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  json j = parse_json(r.out, "retarget --json");
  ASSERT_EQ(j["clips"].size(), 1u);
  EXPECT_EQ(j["clips"][0]["name"], second);

  // Default: the first clip only.
  r = run_chainshift({"retarget", kKayKit, kCesiumMan, "-o", out, "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  j = parse_json(r.out, "retarget --json");
  ASSERT_EQ(j["clips"].size(), 1u);
  EXPECT_EQ(j["clips"][0]["name"], kaykit["clips"][0]["name"]);

  // Every clip: all of them land in the output, after the target's own.
  r = run_chainshift({"retarget", kKayKit, kCesiumMan, "-o", out, "--all-clips", "--json"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  j = parse_json(r.out, "retarget --json");
  EXPECT_EQ(j["clips"].size(), kaykit["clips"].size());
  const json baked = inspect_json(out);
  EXPECT_EQ(baked["clips"].size(), kaykit["clips"].size() + inspect_json(kCesiumMan)["clips"].size());
  for (const auto& c : kaykit["clips"]) {
    const json added = find_clip(baked, c["name"]);
    ASSERT_FALSE(added.is_null()) << c["name"];
    EXPECT_EQ(added["frames"], c["frames"]) << c["name"];
  }
}

TEST(CliRetarget, UnknownClipFailsNamingTheSource) {
  TempDir dir;
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--clip", "Moonwalk"});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(kWalk), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("Moonwalk"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliRetarget, BvhOutputTakesOneClip) {
  TempDir dir;
  const std::string out = dir.file("out.bvh");
  const RunResult r = run_chainshift({"retarget", kKayKit, kCesiumMan, "-o", out, "--all-clips"});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(out), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliRetarget, BrokenInputsFailNamingTheFileAndWriteNothing) {
  TempDir dir;
  const std::string broken = dir.file("broken.glb");
  write_all(broken, read_all(kRigify).substr(0, 200));
  const std::string out = dir.file("out.glb");
  for (const auto& args : std::vector<std::vector<std::string>>{{"retarget", kWalk, broken, "-o", out},
                                                                {"retarget", broken, kCesiumMan, "-o", out},
                                                                {"retarget", dir.file("missing.bvh"), kCesiumMan, "-o", out}}) {
    const RunResult r = run_chainshift(args);
    EXPECT_TRUE(r.failed_cleanly()) << r.describe();
    EXPECT_TRUE(r.err.find(broken) != std::string::npos || r.err.find("missing.bvh") != std::string::npos) << r.err;
    EXPECT_FALSE(fs::exists(out));
  }
  EXPECT_EQ(files_in(dir.path), std::set<std::string>{"broken.glb"});
}

TEST(CliRetarget, BadOutputPathFails) {
  TempDir dir;
  RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", dir.file("out.fbx")});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("out.fbx"), std::string::npos) << r.err;
  r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", dir.file("no/such/folder/out.glb")});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_TRUE(files_in(dir.path).empty());
}

TEST(CliRetarget, GltfOutputWritesItsBufferBeside) {
  TempDir dir;
  const std::string out = dir.file("out.gltf");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  EXPECT_TRUE(fs::exists(out));
  EXPECT_TRUE(fs::exists(dir.file("out.bin")));
  EXPECT_FALSE(find_clip(inspect_json(out), "cesiumman_walk").is_null());
}

// ---- bake ----

// Runs bake with a report and returns the parsed report.
json bake_report(const std::vector<std::string>& args, RunResult& r, const std::string& report) {
  r = run_chainshift(args);
  if (!fs::exists(report)) {
    ADD_FAILURE() << "no report at " << report << "\n" << r.describe();
    return json::object();
  }
  return parse_json(read_all(report), "bake report");
}

TEST(CliBake, TwoSourcesOntoTwoTargets) {
  TempDir dir;
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report({"bake", "--source", kWalk, kFox, "--target", kCesiumMan, kRigify, "--out", out, "--json", report},
                             r, report);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_EQ(j["jobs"].size(), 4u) << j.dump(2);
  EXPECT_EQ(j["succeeded"], 4);
  EXPECT_EQ(j["failed"], 0);
  EXPECT_EQ(j["shard"]["index"], 0);
  EXPECT_EQ(j["shard"]["count"], 1);
  const std::set<std::string> expected = {"cesiumman_walk__CesiumMan.glb", "cesiumman_walk__rigify_human.glb",
                                          "fox_run__CesiumMan.glb", "fox_run__rigify_human.glb"};
  EXPECT_EQ(files_in(out), expected);
  std::set<std::string> reported;
  for (const auto& job : j["jobs"]) {
    EXPECT_TRUE(job["ok"].get<bool>()) << job.dump();
    EXPECT_FALSE(job.contains("error")) << job.dump();
    EXPECT_GE(job["ms"].get<double>(), 0.0);
    ASSERT_TRUE(job["output"].is_string()) << job.dump();
    const std::string output = job["output"];
    EXPECT_TRUE(fs::exists(output)) << output;
    reported.insert(fs::path(output).filename().string());
    ASSERT_EQ(job["clips"].size(), 1u) << job.dump();
    const std::string clip = job["clips"][0]["name"];
    const int frames = job["clips"][0]["frames"];
    EXPECT_EQ(clip, fs::path(job["source"].get<std::string>()).stem().string());
    const json added = find_clip(inspect_json(output), clip);
    ASSERT_FALSE(added.is_null()) << output;
    EXPECT_EQ(added["frames"], frames);
  }
  EXPECT_EQ(reported, expected);
}

TEST(CliBake, ShardRunsOnlyItsJobs) {
  TempDir dir;
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report({"bake", "--source", kWalk, kFox, "--target", kCesiumMan, kRigify, "--out", out, "--json",
                              report, "--shard", "1/2"},
                             r, report);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  // Jobs k = source * 2 + target: the odd ones are both sources onto rigify_human.
  ASSERT_EQ(j["jobs"].size(), 2u) << j.dump(2);
  EXPECT_EQ(j["jobs"][0]["index"], 1);
  EXPECT_EQ(j["jobs"][1]["index"], 3);
  EXPECT_EQ(j["shard"]["index"], 1);
  EXPECT_EQ(j["shard"]["count"], 2);
  EXPECT_EQ(files_in(out), (std::set<std::string>{"cesiumman_walk__rigify_human.glb", "fox_run__rigify_human.glb"}));
  const RunResult help = run_chainshift({"bake", "--help"});
  EXPECT_NE(help.out.find("k % N"), std::string::npos) << help.out;
}

TEST(CliBake, BadShardIsAnError) {
  TempDir dir;
  for (const char* shard : {"2/2", "x/2", "1", "1/0", "-1/2"}) {
    const RunResult r = run_chainshift({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", dir.file("out"), "--shard", shard});
    EXPECT_TRUE(r.exited && r.code == 2 && !r.sanitizer_report()) << shard << "\n" << r.describe();  // a usage error
    EXPECT_NE(r.err.find("--shard"), std::string::npos) << r.err;
  }
}

// A target that does not load fails its jobs only, on either device.
void broken_target_fails_its_jobs_only(const TempDir& dir, const std::string& device) {
  const std::string broken = dir.file("broken.glb");
  write_all(broken, "glTF but not really");
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report(
      {"bake", "--source", kWalk, "--target", kCesiumMan, broken, kRigify, "--out", out, "--json", report, "--device", device}, r,
      report);
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  ASSERT_EQ(j["jobs"].size(), 3u) << j.dump(2);
  EXPECT_EQ(j["succeeded"], 2);
  EXPECT_EQ(j["failed"], 1);
  for (const auto& job : j["jobs"]) {
    if (job["target"] == broken) {
      EXPECT_FALSE(job["ok"].get<bool>());
      ASSERT_TRUE(job["error"].is_string()) << job.dump();
      EXPECT_NE(job["error"].get<std::string>().find(broken), std::string::npos) << job.dump();
      EXPECT_TRUE(job["output"].is_null()) << job.dump();
    } else {
      EXPECT_TRUE(job["ok"].get<bool>()) << job.dump();
      EXPECT_TRUE(fs::exists(job["output"].get<std::string>()));
    }
  }
  EXPECT_NE(r.err.find(broken), std::string::npos) << r.err;
  EXPECT_EQ(files_in(out), (std::set<std::string>{"cesiumman_walk__CesiumMan.glb", "cesiumman_walk__rigify_human.glb"}));
}

TEST(CliBake, ABrokenTargetFailsItsJobsOnly) {
  TempDir dir;
  broken_target_fails_its_jobs_only(dir, "cpu");
}

TEST(CliBake, FolderSourcesAndBvhFormat) {
  TempDir dir;
  const fs::path sources = dir.path / "sources";
  fs::create_directories(sources);
  fs::copy_file(kFox, sources / "b_fox.bvh");
  fs::copy_file(kWalk, sources / "a_walk.bvh");
  write_all((sources / "notes.txt").string(), "not a character");
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report({"bake", "--source", sources.string(), "--target", kCesiumMan, "--out", out, "--json", report,
                              "--format", "bvh", "--jobs", "2"},
                             r, report);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_EQ(j["jobs"].size(), 2u);
  EXPECT_EQ(fs::path(j["jobs"][0]["source"].get<std::string>()).filename(), "a_walk.bvh");  // sorted
  EXPECT_EQ(fs::path(j["jobs"][1]["source"].get<std::string>()).filename(), "b_fox.bvh");
  EXPECT_EQ(files_in(out), (std::set<std::string>{"a_walk__CesiumMan__a_walk.bvh", "b_fox__CesiumMan__b_fox.bvh"}));
  const json baked = inspect_json((fs::path(out) / "a_walk__CesiumMan__a_walk.bvh").string());
  ASSERT_EQ(baked["clips"].size(), 1u);
  EXPECT_EQ(baked["clips"][0]["frames"], 48);
}

TEST(CliBake, SkinOnlyGltfWithClipsAsSource) {
  TempDir dir;
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report({"bake", "--source", kKayKit, "--target", kCesiumMan, "--out", out, "--json", report}, r, report);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_EQ(j["jobs"].size(), 1u);
  const json kaykit = inspect_json(kKayKit);
  EXPECT_EQ(j["jobs"][0]["clips"].size(), kaykit["clips"].size());
  const json baked = inspect_json(j["jobs"][0]["output"].get<std::string>());
  for (const auto& c : kaykit["clips"]) {
    const json added = find_clip(baked, c["name"]);
    ASSERT_FALSE(added.is_null()) << c["name"];
    EXPECT_EQ(added["frames"], c["frames"]);
  }
}

TEST(CliBake, BvhFormatWithManyClipsWritesOneFilePerClip) {
  TempDir dir;
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report({"bake", "--source", kKayKit, "--target", kRigify, "--out", out, "--json", report, "--format", "bvh"},
                             r, report);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  ASSERT_EQ(j["jobs"].size(), 1u);
  const json& job = j["jobs"][0];
  const size_t clips = inspect_json(kKayKit)["clips"].size();
  ASSERT_EQ(job["clips"].size(), clips);
  ASSERT_EQ(job["outputs"].size(), clips);
  EXPECT_EQ(files_in(out).size(), clips);
  for (const auto& c : job["clips"]) {
    const std::string file = c["output"];
    EXPECT_EQ(fs::path(file).filename().string().rfind("KayKit_Rig_Medium_MovementBasic__rigify_human__", 0), 0u) << file;
    EXPECT_EQ(file.find('|', out.size()), std::string::npos) << file;  // "Rig_Medium|Idle" made file-safe
    const json baked = inspect_json(file);
    ASSERT_EQ(baked["clips"].size(), 1u);
    EXPECT_EQ(baked["clips"][0]["frames"], c["frames"]);
  }
}

TEST(CliBake, BadSettingsStopBeforeAnyJob) {
  TempDir dir;
  const std::string settings = dir.file("s.json");
  write_all(settings, R"({"defaults":{"solver":"foo"}})");
  const std::string out = dir.file("out");
  const RunResult r = run_chainshift({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", out, "--settings", settings});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(settings), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("unknown solver 'foo'"), std::string::npos) << r.err;
  EXPECT_TRUE(!fs::exists(out) || files_in(out).empty());
}

TEST(CliBake, MissingSourceIsAnError) {
  TempDir dir;
  const RunResult r =
      run_chainshift({"bake", "--source", dir.file("nothing.bvh"), "--target", kCesiumMan, "--out", dir.file("out")});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("nothing.bvh"), std::string::npos) << r.err;
}


// ---- --device cpu|gpu|auto ----

// The numbers of a BVH file's MOTION section, in order.
std::vector<double> motion_numbers(const std::string& bvh_path) {
  const std::string text = read_all(bvh_path);
  const size_t at = text.find("Frame Time:");
  std::vector<double> numbers;
  if (at == std::string::npos) return numbers;
  std::istringstream in(text.substr(text.find('\n', at) + 1));
  double v = 0.0;
  while (in >> v) numbers.push_back(v);
  return numbers;
}

TEST(CliDevice, GpuAndCpuWriteTheSameMotion) {
  TempDir dir;
  if (!gpu_available(dir.file("probe.glb"))) GTEST_SKIP() << "no Vulkan device (CI=true makes this a failure)";
  // IK off: the backends agree to ~1e-6 of height (gpu_tests), so every BVH number (metres and
  // degrees) agrees to 1e-2 (seen: 5e-4 degrees with joint-to-joint chords, 4.5e-3 on rigify's palms
  // since their chords end between two of CMU's 1 cm finger joints). IK auto: FABRIK's stopping test may stop an iteration apart; 0.05.
  const std::string ik_off = dir.file("ik_off.json");
  write_all(ik_off, R"({"defaults":{"ik":"off"}})");
  for (const bool ik : {false, true}) {
    std::vector<std::vector<double>> numbers;
    for (const std::string device : {"cpu", "gpu"}) {
      const std::string out = dir.file(device + (ik ? "_ik" : "") + ".bvh");
      std::vector<std::string> args = {"retarget", kCmu, kRigify, "-o", out, "--device", device, "--json"};
      if (!ik) args.insert(args.end(), {"--settings", ik_off});
      const RunResult r = run_chainshift(args);
      ASSERT_TRUE(r.succeeded()) << r.describe();
      const json j = parse_json(r.out, "retarget --json");
      EXPECT_EQ(j["device"].get<std::string>().rfind(device == "cpu" ? "CPU" : "GPU", 0), 0u) << j["device"];
      // IK auto plants the legs (the contacts of the clip): on the GPU too, with no CPU fallback.
      for (const auto& note : j["notes"]) EXPECT_EQ(note.get<std::string>().find("on the CPU instead"), std::string::npos) << note;
      numbers.push_back(motion_numbers(out));
    }
    ASSERT_EQ(numbers[0].size(), numbers[1].size());
    ASSERT_GT(numbers[0].size(), 2752u * 67u * 3u);
    double worst = 0.0;
    for (size_t k = 0; k < numbers[0].size(); ++k) worst = std::max(worst, std::abs(numbers[0][k] - numbers[1][k]));
    std::printf("cmu_01_01 -> rigify_human.bvh, IK %s: largest CPU-GPU difference of a BVH number %.3g\n", ik ? "auto" : "off", worst);
    EXPECT_LT(worst, ik ? 0.05 : 1e-2);
  }
}

// Every solver runs in the GPU kernel (issue 13): CCD says nothing of the CPU. A plan over the
// kernel's loop budget (on a CPU implementation of Vulkan only: DLS with 2000 iterations) runs on
// the CPU, and the command says so.
TEST(CliDevice, GpuRunsCcdAndSaysWhenAPlanFallsBackToTheCpu) {
  TempDir dir;
  if (!gpu_available(dir.file("probe.glb"))) GTEST_SKIP() << "no Vulkan device (CI=true makes this a failure)";
  const std::string ccd = dir.file("ccd.json"), dls = dir.file("dls.json");
  write_all(ccd, R"({"defaults":{"ik":"auto","solver":"ccd"}})");
  write_all(dls, R"({"defaults":{"ik":"on","solver":"jacobian","iterations":2000}})");
  const RunResult a = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", dir.file("a.glb"), "--device", "gpu", "--settings", ccd});
  ASSERT_TRUE(a.succeeded()) << a.describe();
  EXPECT_EQ(a.out.find("run on the CPU instead of the GPU"), std::string::npos) << a.out;
  const RunResult b = run_chainshift({"retarget", kCmu, kCesiumMan, "-o", dir.file("b.glb"), "--device", "gpu", "--settings", dls});
  ASSERT_TRUE(b.succeeded()) << b.describe();
  if (b.out.find("a CPU implementation") == std::string::npos) return;  // a GPU: no loop budget to exceed
  EXPECT_NE(b.out.find("run on the CPU instead of the GPU"), std::string::npos) << b.out;
  EXPECT_NE(b.out.find("loop iterations"), std::string::npos) << b.out;
}

TEST(CliDevice, BakeOnTheGpuGivesEveryJob) {
  TempDir dir;
  if (!gpu_available(dir.file("probe.glb"))) GTEST_SKIP() << "no Vulkan device (CI=true makes this a failure)";
  const std::string out = dir.file("out"), report = dir.file("report.json");
  RunResult r;
  const json j = bake_report({"bake", "--source", kWalk, kFox, kKayKit, "--target", kCesiumMan, kRigify, "--out", out, "--json",
                              report, "--device", "gpu"},
                             r, report);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  EXPECT_EQ(j["succeeded"], 6) << j.dump(2);
  EXPECT_EQ(j["device"].get<std::string>().rfind("GPU", 0), 0u) << j["device"];
  for (const auto& job : j["jobs"]) {
    const json added = inspect_json(job["output"]);
    for (const auto& c : job["clips"]) {
      const json clip = find_clip(added, c["name"]);
      ASSERT_FALSE(clip.is_null()) << job.dump();
      EXPECT_EQ(clip["frames"], c["frames"]);
    }
  }
}

TEST(CliDevice, OnTheGpuABrokenTargetFailsItsJobsOnly) {
  TempDir dir;
  if (!gpu_available(dir.file("probe.glb"))) GTEST_SKIP() << "no Vulkan device (CI=true makes this a failure)";
  broken_target_fails_its_jobs_only(dir, "gpu");
}

TEST(CliDevice, UnknownDeviceIsAnError) {
  TempDir dir;
  const std::string out = dir.file("out.glb");
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", out, "--device", "tpu"});
  EXPECT_TRUE(r.exited && r.code == 2 && !r.sanitizer_report()) << r.describe();  // a usage error
  EXPECT_NE(r.err.find("--device: 'tpu'"), std::string::npos) << r.err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(CliDevice, AutoSaysWhichItChose) {
  TempDir dir;
  const RunResult r = run_chainshift({"retarget", kWalk, kCesiumMan, "-o", dir.file("out.glb"), "--device", "auto"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  EXPECT_TRUE(r.out.find(" on CPU (auto: ") != std::string::npos || r.out.find(" on GPU: ") != std::string::npos) << r.out;
}

}  // namespace
}  // namespace chainshift
