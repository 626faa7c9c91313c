// The chainshift executable, run as a user would: `inspect` on the bundled files (JSON and text),
// clip selection, and bad input (missing, truncated and garbage files), which must end with exit
// code 1 and a message naming the file, never a crash.
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "run_chainshift.h"

namespace chainshift {
namespace {

std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

using testing::TempDir;

using testing::lines_of;
using testing::read_all;
using testing::run_chainshift;
using testing::RunResult;
using testing::write_all;

// Runs `inspect FILE --json` and parses what it prints.
nlohmann::json inspect_json(const std::string& file) {
  const RunResult r = run_chainshift({"inspect", file, "--json"});
  EXPECT_TRUE(r.exited && r.code == 0) << r.describe();
  EXPECT_FALSE(r.sanitizer_report()) << r.describe();
  try {
    return nlohmann::json::parse(r.out);
  } catch (const nlohmann::json::exception& e) {
    ADD_FAILURE() << "not JSON: " << e.what() << "\n" << r.describe();
    return nlohmann::json::object();
  }
}

// The keys every `inspect --json` answer has, with their types and internal consistency.
void expect_inspect_schema(const nlohmann::json& j) {
  ASSERT_TRUE(j.is_object());
  ASSERT_TRUE(j.contains("joints") && j["joints"].is_array()) << j.dump().substr(0, 500);
  ASSERT_TRUE(j.contains("root") && j["root"].is_string());
  ASSERT_TRUE(j.contains("height") && j["height"].is_number());
  ASSERT_TRUE(j.contains("clips") && j["clips"].is_array());
  ASSERT_TRUE(j.contains("chains") && j["chains"].is_array());
  ASSERT_FALSE(j["joints"].empty());
  EXPECT_GT(j["height"].get<double>(), 0.0);

  std::map<std::string, int> seen;
  int roots = 0;
  for (const auto& joint : j["joints"]) {
    ASSERT_TRUE(joint.contains("name") && joint["name"].is_string()) << joint.dump();
    ASSERT_TRUE(joint.contains("parent")) << joint.dump();
    const std::string name = joint["name"].get<std::string>();
    if (joint["parent"].is_null()) {
      ++roots;
      EXPECT_EQ(name, j["root"].get<std::string>());
    } else {
      ASSERT_TRUE(joint["parent"].is_string()) << joint.dump();
      // Parents come before children.
      EXPECT_TRUE(seen.count(joint["parent"].get<std::string>())) << name << " listed before its parent";
    }
    EXPECT_EQ(seen.count(name), 0u) << "duplicate joint " << name;
    seen[name] = 1;
  }
  EXPECT_EQ(roots, 1);
  EXPECT_EQ(j["joints"][0]["name"], j["root"]);

  for (const auto& clip : j["clips"]) {
    ASSERT_TRUE(clip.contains("name") && clip["name"].is_string()) << clip.dump();
    ASSERT_TRUE(clip.contains("frames") && clip["frames"].is_number_integer()) << clip.dump();
    ASSERT_TRUE(clip.contains("fps") && clip["fps"].is_number()) << clip.dump();
    ASSERT_TRUE(clip.contains("duration") && clip["duration"].is_number()) << clip.dump();
    EXPECT_GT(clip["frames"].get<int>(), 0) << clip.dump();
    EXPECT_GE(clip["duration"].get<double>(), 0.0) << clip.dump();
  }
}

TEST(CliInspectJson, RobotExpressive) {
  const nlohmann::json j = inspect_json(data_path("RobotExpressive.glb"));
  expect_inspect_schema(j);
  EXPECT_EQ(j["joints"].size(), 43u);
  EXPECT_EQ(j["root"], "Bone");
  ASSERT_EQ(j["clips"].size(), 14u);
  bool walking = false;
  for (const auto& clip : j["clips"]) {
    EXPECT_NEAR(clip["fps"].get<double>(), 24.0, 0.1) << clip.dump();
    if (clip["name"] == "Walking") walking = true;
  }
  EXPECT_TRUE(walking);
}

TEST(CliInspectJson, CmuBvh) {
  const nlohmann::json j = inspect_json(data_path("cmu_01_01.bvh"));
  expect_inspect_schema(j);
  ASSERT_TRUE(j.contains("joint_count"));
  EXPECT_EQ(j["joint_count"], 31);
  EXPECT_EQ(j["end_sites"], 7);
  EXPECT_EQ(j["joints"].size(), 38u);  // End Sites are listed as leaf joints
  EXPECT_EQ(j["root"], "Hips");
  ASSERT_EQ(j["clips"].size(), 1u);
  const auto& clip = j["clips"][0];
  EXPECT_EQ(clip["frames"], 2752);
  EXPECT_NEAR(clip["fps"].get<double>(), 120.0, 0.1);
  EXPECT_NEAR(clip["duration"].get<double>(), 22.933, 1e-3);
}

TEST(CliInspectJson, CesiumManGltfWithSeparateBuffer) {
  const nlohmann::json j = inspect_json(data_path("cesiumman/CesiumMan.gltf"));
  expect_inspect_schema(j);
  EXPECT_EQ(j["joints"].size(), 19u);
  EXPECT_EQ(j["clips"].size(), 1u);
}

size_t indent_of(const std::string& line) {
  const size_t first = line.find_first_not_of(' ');
  return first == std::string::npos ? line.size() : first;
}

// The first whitespace-separated word of a line.
std::string first_word(const std::string& line) {
  std::istringstream in(line);
  std::string word;
  in >> word;
  return word;
}

// The text output lists every joint as a tree (children indented deeper than their parent, in
// hierarchy order) and one line per clip starting with its name and showing its frame count.
void expect_text_matches_json(const std::string& file) {
  const nlohmann::json j = inspect_json(file);
  const RunResult r = run_chainshift({"inspect", file});
  ASSERT_TRUE(r.exited && r.code == 0) << r.describe();
  EXPECT_FALSE(r.sanitizer_report()) << r.describe();
  const std::vector<std::string> lines = lines_of(r.out);

  std::map<std::string, size_t> indent;
  size_t next = 0;
  for (const auto& joint : j["joints"]) {
    const std::string name = joint["name"].get<std::string>();
    size_t at = next;
    while (at < lines.size() && first_word(lines[at]) != name) ++at;
    ASSERT_LT(at, lines.size()) << "joint " << name << " not in the tree, in order:\n" << r.out;
    indent[name] = indent_of(lines[at]);
    if (!joint["parent"].is_null()) {
      EXPECT_GT(indent[name], indent[joint["parent"].get<std::string>()]) << "joint " << name << " line: " << lines[at];
    }
    next = at + 1;
  }

  for (const auto& clip : j["clips"]) {
    const std::string name = clip["name"].get<std::string>();
    const std::string frames = std::to_string(clip["frames"].get<int>());
    const auto after_tree = lines.begin() + static_cast<std::ptrdiff_t>(next);
    const bool found = std::any_of(after_tree, lines.end(), [&](const std::string& l) {
      return first_word(l) == name && l.find(frames) != std::string::npos;
    });
    EXPECT_TRUE(found) << "no line for clip " << name << " with " << frames << " frames:\n" << r.out;
  }
}

TEST(CliInspectText, RobotExpressiveTreeAndClips) { expect_text_matches_json(data_path("RobotExpressive.glb")); }
TEST(CliInspectText, CmuTreeAndClip) {
  expect_text_matches_json(data_path("cmu_01_01.bvh"));
  const RunResult r = run_chainshift({"inspect", data_path("cmu_01_01.bvh")});
  EXPECT_NE(r.out.find("End Site"), std::string::npos) << r.out;
}
TEST(CliInspectText, CesiumManTreeAndClip) { expect_text_matches_json(data_path("cesiumman/CesiumMan.gltf")); }

TEST(CliInspectClip, SelectsOneClip) {
  const RunResult r = run_chainshift({"inspect", data_path("RobotExpressive.glb"), "--clip", "Walking", "--json"});
  ASSERT_TRUE(r.exited && r.code == 0) << r.describe();
  const nlohmann::json j = nlohmann::json::parse(r.out);
  expect_inspect_schema(j);
  ASSERT_EQ(j["clips"].size(), 1u);
  EXPECT_EQ(j["clips"][0]["name"], "Walking");
  EXPECT_EQ(j["joints"].size(), 43u);  // the skeleton is still shown whole

  const RunResult text = run_chainshift({"inspect", data_path("RobotExpressive.glb"), "--clip", "Walking"});
  ASSERT_TRUE(text.exited && text.code == 0) << text.describe();
  int clip_lines = 0;
  for (const std::string& l : lines_of(text.out)) {
    const std::string w = first_word(l);
    if (w == "Walking" || w == "Wave" || w == "Dance" || w == "Idle" || w == "WalkJump") ++clip_lines;
  }
  EXPECT_EQ(clip_lines, 1) << text.out;
}

TEST(CliInspectClip, UnknownClipFailsNamingTheFile) {
  const std::string file = data_path("RobotExpressive.glb");
  const RunResult r = run_chainshift({"inspect", file, "--clip", "NoSuch"});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(file), std::string::npos) << r.describe();
  EXPECT_NE(r.err.find("NoSuch"), std::string::npos) << r.describe();
}

// Bad input: exit code 1 (a chainshift::Error), a message on stderr naming the file, no crash.
void expect_clean_failure(const std::string& file, const std::string& what) {
  for (const bool json : {false, true}) {
    std::vector<std::string> args = {"inspect", file};
    if (json) args.push_back("--json");
    const RunResult r = run_chainshift(args);
    ASSERT_TRUE(r.exited) << what << ": crashed\n" << r.describe();
    EXPECT_FALSE(r.sanitizer_report()) << what << "\n" << r.describe();
    EXPECT_EQ(r.code, 1) << what << "\n" << r.describe();
    EXPECT_NE(r.err.find(file), std::string::npos) << what << ": stderr does not name the file\n" << r.describe();
  }
}

TEST(CliBadInput, MissingFile) {
  TempDir tmp;
  expect_clean_failure(tmp.file("does_not_exist.glb"), "missing .glb");
  expect_clean_failure(tmp.file("does_not_exist.bvh"), "missing .bvh");
  expect_clean_failure(tmp.file("does_not_exist.gltf"), "missing .gltf");
}

TEST(CliBadInput, TruncatedGlb) {
  TempDir tmp;
  const std::string bytes = read_all(data_path("RobotExpressive.glb"));
  ASSERT_GT(bytes.size(), 1000u);
  for (const size_t size : {size_t{0}, size_t{4}, size_t{12}, size_t{20}, size_t{100}, size_t{1000}, bytes.size() / 2,
                            bytes.size() - 1}) {
    const std::string file = tmp.file("robot_cut_" + std::to_string(size) + ".glb");
    write_all(file, bytes.substr(0, size));
    expect_clean_failure(file, "RobotExpressive.glb cut to " + std::to_string(size) + " bytes");
  }
}

TEST(CliBadInput, GarbageBvh) {
  TempDir tmp;
  const std::map<std::string, std::string> cases = {
      {"empty.bvh", ""},
      {"words.bvh", "this is not a motion capture file\n"},
      {"binary.bvh", std::string("\x00\x01\xff\xfe HIERARCHY \x7f\x80", 16)},
      {"no_motion.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Yrotation Xrotation\n}\n"},
      {"bad_offset.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET zero 0 0\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n"},
      {"bad_channels.bvh", "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 99 Xposition\n}\nMOTION\n"},
      {"unclosed.bvh",
       "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Yrotation Xrotation\n JOINT A\n {\n"},
  };
  for (const auto& [name, text] : cases) {
    const std::string file = tmp.file(name);
    write_all(file, text);
    expect_clean_failure(file, name);
  }
}

TEST(CliBadInput, TruncatedBvh) {
  TempDir tmp;
  const std::string bytes = read_all(data_path("cmu_01_01.bvh"));
  const size_t motion = bytes.find("MOTION");
  ASSERT_NE(motion, std::string::npos);
  // Cut inside the hierarchy, where no valid file can result.
  for (const size_t size : {size_t{10}, size_t{200}, motion / 2, motion - 1}) {
    const std::string file = tmp.file("cmu_cut_" + std::to_string(size) + ".bvh");
    write_all(file, bytes.substr(0, size));
    expect_clean_failure(file, "cmu_01_01.bvh cut to " + std::to_string(size) + " bytes");
  }
}

TEST(CliBadInput, GltfWithoutItsBuffer) {
  TempDir tmp;
  const std::string file = tmp.file("CesiumMan.gltf");
  write_all(file, read_all(data_path("cesiumman/CesiumMan.gltf")));  // CesiumMan_data.bin left behind
  expect_clean_failure(file, "CesiumMan.gltf without its .bin");
}

TEST(CliBadInput, GarbageGltfJson) {
  TempDir tmp;
  const std::string broken = tmp.file("broken.gltf");
  write_all(broken, "{\"asset\": {\"version\": \"2.0\"}, \"nodes\": [");
  expect_clean_failure(broken, "unterminated glTF JSON");
  const std::string not_json = tmp.file("not_json.gltf");
  write_all(not_json, "HIERARCHY\nROOT Hips\n");
  expect_clean_failure(not_json, "glTF that is not JSON");
}

TEST(CliUsage, NoSubcommandOrMissingFileArgumentIsAUsageError) {
  for (const std::vector<std::string>& args : {std::vector<std::string>{}, std::vector<std::string>{"inspect"}}) {
    const RunResult r = run_chainshift(args);
    ASSERT_TRUE(r.exited) << r.describe();
    EXPECT_EQ(r.code, 2) << r.describe();
    EXPECT_EQ(r.err.rfind("chainshift:", 0), 0u) << r.describe();
  }
}

}  // namespace
}  // namespace chainshift
