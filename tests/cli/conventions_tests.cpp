// What a newcomer meets first: exit codes (0 success, 1 a bad file or a failed job, 2 a usage
// error) with "chainshift:" error lines naming the flag or file, no output ever written over an
// input of the same run (by file identity, not by name), unique clip names in outputs, bake's job
// numbering.
#include <gtest/gtest.h>

#include <filesystem>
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
using testing::lines_of;
using testing::read_all;
using testing::run_chainshift;
using testing::RunResult;
using testing::TempDir;

std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

const std::string kCmu = data_path("cmu_01_01.bvh");
const std::string kRobot = data_path("RobotExpressive.glb");
const std::string kWalk = data_path("cesiumman_walk.bvh");
const std::string kCesiumMan = data_path("cesiumman/CesiumMan.gltf");

// Exit code 2, every stderr line starting with "chainshift:", each of `mentions` named, short lines.
void expect_usage_error(const std::vector<std::string>& args, const std::vector<std::string>& mentions) {
  std::string cmd;
  for (const auto& a : args) cmd += " " + a;
  const RunResult r = run_chainshift(args);
  ASSERT_TRUE(r.exited) << cmd << "\n" << r.describe();
  EXPECT_FALSE(r.sanitizer_report()) << cmd << "\n" << r.describe();
  EXPECT_EQ(r.code, 2) << cmd << "\n" << r.describe();
  EXPECT_TRUE(r.out.empty()) << cmd << "\n" << r.describe();
  const std::vector<std::string> lines = lines_of(r.err);
  ASSERT_FALSE(lines.empty()) << cmd;
  for (const std::string& l : lines) {
    EXPECT_EQ(l.rfind("chainshift:", 0), 0u) << cmd << ": line without the prefix: " << l;
    EXPECT_LT(l.size(), 200u) << cmd << ": " << l;
  }
  for (const std::string& m : mentions) EXPECT_NE(r.err.find(m), std::string::npos) << cmd << ": no '" << m << "' in\n" << r.err;
}

TEST(CliExitCodes, UnknownOrMissingSubcommand) {
  const std::string list = "inspect, match, retarget, bake";
  expect_usage_error({"frobnicate"}, {"unknown subcommand 'frobnicate'", list});
  expect_usage_error({}, {"subcommand", list});
  expect_usage_error({"--bogus"}, {"unknown flag '--bogus'", list});
}

TEST(CliExitCodes, UnknownFlagOrArgument) {
  expect_usage_error({"inspect", kCmu, "--bogus"}, {"inspect", "unknown flag '--bogus'"});
  expect_usage_error({"inspect", kCmu, "extra.bvh"}, {"unexpected argument 'extra.bvh'"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", "x.glb", "--frobnicate", "1"}, {"'--frobnicate'"});
  expect_usage_error({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", "o", "--nope"}, {"'--nope'"});
}

TEST(CliExitCodes, MissingRequiredArguments) {
  expect_usage_error({"inspect"}, {"inspect", "file"});
  expect_usage_error({"retarget", kWalk, kCesiumMan}, {"--output"});
  expect_usage_error({"bake", "--source", kWalk, "--out", "o"}, {"--target"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", "x.glb", "--clip"}, {"--clip"});
}

TEST(CliExitCodes, BadFlagValues) {
  TempDir dir;
  const std::string out = dir.file("x.glb");
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--fps", "abc"}, {"--fps", "'abc' is not a number"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--fps", "-1"}, {"--fps", "'-1'"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--threads", "two"}, {"--threads", "'two'"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--threads", "1.5"}, {"--threads", "'1.5'"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--device", "tpu"}, {"--device", "'tpu'", "cpu, gpu, auto"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--weights", "root=x"}, {"--weights", "root=x"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--up-source", "sideways"}, {"--up-source", "'sideways'"});
  expect_usage_error({"match", kWalk, kCesiumMan, "--forward-target", "Q"}, {"--forward-target", "'Q'"});
  expect_usage_error({"match", kWalk, kCesiumMan, "--weights", "bogus=1"}, {"--weights", "bogus"});
  expect_usage_error({"retarget", kWalk, kCesiumMan, "-o", out, "--clip", "a", "--all-clips"}, {"--clip", "--all-clips"});
  const std::string bake_out = dir.file("bake");
  expect_usage_error({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", bake_out, "--jobs", "0"}, {"--jobs", "'0'"});
  expect_usage_error({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", bake_out, "--format", "fbx"},
                     {"--format", "'fbx'", "glb, gltf, bvh"});
  expect_usage_error({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", bake_out, "--shard", "3/2"}, {"--shard", "3/2"});
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(bake_out));
}

TEST(CliExitCodes, HelpSucceeds) {
  for (const char* sub : {"inspect", "match", "retarget", "bake"}) {
    const RunResult r = run_chainshift({sub, "--help"});
    EXPECT_TRUE(r.succeeded()) << sub << "\n" << r.describe();
    EXPECT_NE(r.out.find("--help"), std::string::npos) << r.out;
  }
  EXPECT_TRUE(run_chainshift({"--help"}).succeeded());
}

TEST(CliExitCodes, BadFileIsOneAndNamesTheFile) {
  TempDir dir;
  const RunResult r = run_chainshift({"retarget", dir.file("missing.bvh"), kCesiumMan, "-o", dir.file("x.glb")});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_EQ(r.err.rfind("chainshift:", 0), 0u) << r.err;
  EXPECT_NE(r.err.find("missing.bvh"), std::string::npos) << r.err;
}

// ---- no output over an input ----

struct Copies {
  TempDir dir;
  std::string robot = dir.file("r.glb"), cmu = dir.file("c.bvh");
  std::string robot_bytes = read_all(kRobot), cmu_bytes = read_all(kCmu);
  Copies() {
    fs::copy_file(kRobot, robot);
    fs::copy_file(kCmu, cmu);
  }
  void expect_untouched() const {
    EXPECT_TRUE(read_all(robot) == robot_bytes) << robot << " changed";
    EXPECT_TRUE(read_all(cmu) == cmu_bytes) << cmu << " changed";
  }
};

void expect_refused(const std::vector<std::string>& args, const std::string& input) {
  std::string cmd;
  for (const auto& a : args) cmd += " " + a;
  const RunResult r = run_chainshift(args);
  EXPECT_TRUE(r.failed_cleanly()) << cmd << "\n" << r.describe();
  EXPECT_EQ(r.err.rfind("chainshift:", 0), 0u) << cmd << "\n" << r.err;
  EXPECT_NE(r.err.find("would overwrite"), std::string::npos) << cmd << "\n" << r.err;
  EXPECT_NE(r.err.find(input), std::string::npos) << cmd << "\n" << r.err;
}

TEST(CliNoOverwrite, RetargetOutputThatIsAnInput) {
  Copies c;
  expect_refused({"retarget", c.robot, c.robot, "-o", c.robot}, c.robot);
  expect_refused({"retarget", c.cmu, c.robot, "-o", c.cmu}, c.cmu);
  expect_refused({"retarget", c.cmu, c.robot, "-o", c.robot}, c.robot);
  c.expect_untouched();
}

TEST(CliNoOverwrite, ComparedByIdentityNotByName) {
  Copies c;
  // Another spelling of the same path, a hard link and a symbolic link.
  const std::string spelled = (c.dir.path / "." / ".." / c.dir.path.filename() / "r.glb").string();
  expect_refused({"retarget", c.cmu, c.robot, "-o", spelled}, c.robot);
  const std::string hard = c.dir.file("hard.glb");
  fs::create_hard_link(c.robot, hard);
  expect_refused({"retarget", c.cmu, c.robot, "-o", hard}, c.robot);
  const std::string soft = c.dir.file("soft.bvh");
  fs::create_symlink(c.cmu, soft);
  expect_refused({"retarget", soft, c.robot, "-o", c.cmu}, soft);
  c.expect_untouched();
  // A copy is another file: writing over it is fine.
  const std::string copy = c.dir.file("copy.glb");
  fs::copy_file(c.robot, copy);
  EXPECT_TRUE(run_chainshift({"retarget", c.cmu, c.robot, "-o", copy}).succeeded());
  c.expect_untouched();
}

TEST(CliNoOverwrite, OtherInputsOfRetargetAndMatch) {
  Copies c;
  // A settings or mapping file with an output's extension, given as the output.
  const std::string settings = c.dir.file("settings.bvh");
  testing::write_all(settings, "{}");
  expect_refused({"retarget", c.cmu, c.robot, "--settings", settings, "-o", settings}, "--settings");
  EXPECT_EQ(read_all(settings), "{}");
  const std::string mapping = c.dir.file("mapping.json");
  ASSERT_TRUE(run_chainshift({"match", c.cmu, c.robot, "-o", mapping}).succeeded());
  const std::string mapping_bytes = read_all(mapping);
  const std::string mapping_glb = c.dir.file("mapping.glb");
  fs::create_hard_link(mapping, mapping_glb);
  expect_refused({"retarget", c.cmu, c.robot, "--mapping", mapping, "-o", mapping_glb}, "--mapping");
  EXPECT_EQ(read_all(mapping), mapping_bytes);
  expect_refused({"match", c.cmu, c.robot, "-o", c.cmu}, c.cmu);
  expect_refused({"match", c.cmu, c.robot, "--controls-from-target", c.robot, "-o", c.robot}, c.robot);
  c.expect_untouched();
}

TEST(CliNoOverwrite, GltfOutputBesideItsTargetKeepsTheTargetsBuffer) {
  TempDir dir;
  fs::copy(fs::path(kCesiumMan).parent_path(), dir.path / "cm");
  const std::string target = (dir.path / "cm" / "CesiumMan.gltf").string();
  const fs::path buffer = dir.path / "cm" / "CesiumMan_data.bin";
  ASSERT_TRUE(fs::exists(buffer));
  const std::string bytes = read_all(buffer);
  // out.gltf writes CesiumMan_data.bin beside it: the target's own buffer.
  expect_refused({"retarget", kWalk, target, "-o", (dir.path / "cm" / "CesiumMan_data.gltf").string()}, "CesiumMan_data.bin");
  EXPECT_EQ(read_all(buffer), bytes);
}

TEST(CliNoOverwrite, BakeOutputsAndReport) {
  Copies c;
  const fs::path out = c.dir.path / "out";
  fs::create_directories(out);
  // The output c__r.glb already exists as a hard link to the target.
  fs::create_hard_link(c.robot, out / "c__r.glb");
  const std::string report = c.dir.file("report.json");
  const RunResult r = run_chainshift({"bake", "--source", c.cmu, "--target", c.robot, "--out", out.string(), "--json", report});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("would overwrite"), std::string::npos) << r.err;
  const json j = json::parse(read_all(report));
  ASSERT_EQ(j["jobs"].size(), 1u);
  EXPECT_FALSE(j["jobs"][0]["ok"].get<bool>());
  c.expect_untouched();
  // The report over a source.
  expect_refused({"bake", "--source", c.cmu, "--target", c.robot, "--out", out.string(), "--json", c.cmu}, c.cmu);
  c.expect_untouched();
  // --format bvh into the sources' own folder, run twice: the second run's sources include the
  // first run's output c__r__c.bvh, which job (c.bvh, r.glb) would write again.
  const fs::path folder = c.dir.path / "mocap";
  fs::create_directories(folder);
  fs::copy_file(c.cmu, folder / "c.bvh");
  const std::vector<std::string> twice = {"bake", "--source", folder.string(), "--target", c.robot, "--out", folder.string(),
                                          "--format", "bvh", "--jobs", "1"};
  ASSERT_TRUE(run_chainshift(twice).succeeded());
  ASSERT_TRUE(fs::exists(folder / "c__r__c.bvh"));
  const std::string first_output = read_all(folder / "c__r__c.bvh");
  const RunResult again = run_chainshift(twice);
  EXPECT_TRUE(again.failed_cleanly()) << again.describe();
  EXPECT_NE(again.err.find("would overwrite"), std::string::npos) << again.err;
  EXPECT_EQ(read_all(folder / "c__r__c.bvh"), first_output);
}

TEST(CliBakeOut, AFileIsNotAFolder) {
  TempDir dir;
  const std::string file = dir.file("taken");
  testing::write_all(file, "x");
  const RunResult r = run_chainshift({"bake", "--source", kWalk, "--target", kCesiumMan, "--out", file});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("--out " + file + ": is a file, not a folder"), std::string::npos) << r.err;
  EXPECT_EQ(read_all(file), "x");
}

// ---- clip names ----

json run_json(const std::vector<std::string>& args) {
  const RunResult r = run_chainshift(args);
  EXPECT_TRUE(r.succeeded()) << r.describe();
  try {
    return json::parse(r.out);
  } catch (const json::exception& e) {
    ADD_FAILURE() << "not JSON: " << e.what() << "\n" << r.describe();
    return json::object();
  }
}

TEST(CliClipNames, ACollidingClipGetsASuffixAndCanBeReached) {
  TempDir dir;
  const std::string out = dir.file("self.glb");
  const json report = run_json({"retarget", kRobot, kRobot, "--clip", "Dance", "-o", out, "--json"});
  ASSERT_EQ(report["clips"].size(), 1u) << report.dump(2);
  EXPECT_EQ(report["clips"][0]["name"], "Dance.1");
  EXPECT_EQ(report["clips"][0]["source_clip"], "Dance");
  bool noted = false;
  for (const auto& n : report["notes"]) noted |= n.get<std::string>().find("'Dance.1'") != std::string::npos;
  EXPECT_TRUE(noted) << report["notes"].dump();

  const json inspected = run_json({"inspect", out, "--json"});
  std::set<std::string> names;
  for (const auto& c : inspected["clips"]) EXPECT_TRUE(names.insert(c["name"].get<std::string>()).second) << c["name"];
  EXPECT_EQ(names.size(), 15u);
  const json dance = run_json({"inspect", out, "--clip", "Dance", "--json"});
  const json dance1 = run_json({"inspect", out, "--clip", "Dance.1", "--json"});
  ASSERT_EQ(dance1["clips"].size(), 1u);
  EXPECT_EQ(dance1["clips"][0]["name"], "Dance.1");
  EXPECT_EQ(dance1["clips"][0]["frames"], report["clips"][0]["frames"]);
  EXPECT_NEAR(dance1["clips"][0]["duration"].get<double>(), dance["clips"][0]["duration"].get<double>(), 1e-3);

  // Dance.1 as the source clip of another run, onto the output that has it: Dance.1.1.
  const std::string again = dir.file("again.glb");
  const json second = run_json({"retarget", out, out, "--clip", "Dance.1", "-o", again, "--json"});
  EXPECT_EQ(second["clips"][0]["name"], "Dance.1.1");
  EXPECT_EQ(second["clips"][0]["source_clip"], "Dance.1");
  const RunResult text = run_chainshift({"retarget", out, kRobot, "--clip", "Dance", "-o", dir.file("text.glb")});
  ASSERT_TRUE(text.succeeded()) << text.describe();
  EXPECT_NE(text.out.find("Dance.1"), std::string::npos) << text.out;
  EXPECT_NE(text.out.find("source clip 'Dance'"), std::string::npos) << text.out;
}

TEST(CliClipNames, BakeReportsTheNamesUsed) {
  TempDir dir;
  const std::string report = dir.file("report.json");
  const RunResult r = run_chainshift({"bake", "--source", kRobot, "--target", kRobot, "--out", dir.file("out"), "--json", report});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const json j = json::parse(read_all(report));
  ASSERT_EQ(j["jobs"].size(), 1u);
  const json& job = j["jobs"][0];
  const json baked = run_json({"inspect", job["output"].get<std::string>(), "--json"});
  std::set<std::string> in_file;
  for (const auto& c : baked["clips"]) EXPECT_TRUE(in_file.insert(c["name"].get<std::string>()).second) << c["name"];
  EXPECT_EQ(in_file.size(), 28u);
  for (const auto& c : job["clips"]) {
    EXPECT_EQ(c["name"].get<std::string>(), c["source_clip"].get<std::string>() + ".1") << c.dump();
    EXPECT_TRUE(in_file.count(c["name"].get<std::string>())) << c.dump();
  }
}

TEST(CliClipNames, InspectUnknownClipListsTheClips) {
  const RunResult r = run_chainshift({"inspect", kRobot, "--clip", "nosuch"});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  for (const char* name : {"'nosuch'", "'Dance'", "'Walking'", "'Wave'"}) EXPECT_NE(r.err.find(name), std::string::npos) << r.err;
}

TEST(CliBakeProgress, NumbersJobsLikeTheReport) {
  TempDir dir;
  const std::string report = dir.file("report.json");
  const RunResult r = run_chainshift({"bake", "--source", kWalk, data_path("fox_run.bvh"), "--target", kCesiumMan,
                                      data_path("rigify_human.glb"), "--out", dir.file("out"), "--json", report, "--shard", "1/2"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const json j = json::parse(read_all(report));
  ASSERT_EQ(j["jobs"].size(), 2u);
  for (const auto& job : j["jobs"]) {
    const std::string line = "job " + std::to_string(job["index"].get<int>()) + " (";
    EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  }
  EXPECT_EQ(r.out.find("job 0 ("), std::string::npos) << r.out;  // job 0 is shard 0's
}

}  // namespace
}  // namespace chainshift
