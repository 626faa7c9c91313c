// FBX through the command: inspect, match, retarget and bake take .fbx sources and targets; an FBX
// target is written as a glTF with its meshes; a bad FBX is exit code 1 with the file named.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>

#include <nlohmann/json.hpp>

#include "../cli/run_chainshift.h"
#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using testing::data_path;
using testing::run_chainshift;
using testing::RunResult;
using testing::TempDir;

TEST(FbxCli, InspectMatchRetargetAndBakeTakeFbx) {
  TempDir dir;
  RunResult r = run_chainshift({"inspect", data_path("fbx/robot_m.fbx"), "--json"});
  ASSERT_EQ(r.code, 0) << r.describe();
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["format"], "fbx");
  EXPECT_EQ(j["clips"].size(), 1u);

  r = run_chainshift({"match", data_path("fbx/kaykit_movement_cm_z.fbx"), data_path("fbx/robot_m.fbx")});
  ASSERT_EQ(r.code, 0) << r.describe();

  // FBX source onto a glTF target: the target's asset plus the new clip.
  const std::string out = dir.file("kaykit_on_robot.glb");
  r = run_chainshift({"retarget", data_path("fbx/kaykit_movement_cm_z_ascii.fbx"), data_path("RobotExpressive.glb"), "-o", out, "--clip",
                      "Rig_Medium|Rig_Medium|Walking_A_Rig_Medium"});
  ASSERT_EQ(r.code, 0) << r.describe();
  const Character robot = io::load_character(out).take();
  EXPECT_EQ(robot.clips.size(), 15u);  // 14 of its own + the new one
  // glTF source onto an FBX target: a glTF with the target's joints, its meshes skinned to them, and
  // the clip; it reads back as the same character.
  const std::string out2 = dir.file("fox_on_wolf.gltf");
  r = run_chainshift({"retarget", data_path("Fox.glb"), data_path("fbx/wolf_cm_z.fbx"), "-o", out2, "--clip", "Run"});
  ASSERT_EQ(r.code, 0) << r.describe();
  const Character wolf_in = io::load_character(data_path("fbx/wolf_cm_z.fbx")).take();
  const Character wolf_out = io::load_character(out2).take();
  for (const std::string& joint : wolf_in.skeleton.names) EXPECT_GE(wolf_out.skeleton.find(joint), 0) << joint;
  ASSERT_EQ(wolf_out.clips.size(), 1u);
  EXPECT_EQ(wolf_out.clips[0].name, "Run");
  const io::CharacterMeshes meshes_in = io::read_meshes(wolf_in).take(), meshes_out = io::read_meshes(wolf_out).take();
  EXPECT_EQ(meshes_out.primitives.size(), meshes_in.primitives.size());
  EXPECT_EQ(meshes_out.primitives.size(), 4u);  // Blender's Wolf: body, eyes, ...

  // bake takes a folder's .fbx files.
  fs::create_directories(dir.path / "src");
  fs::copy_file(data_path("fbx/fox_cm_z.fbx"), dir.path / "src" / "fox.fbx");
  r = run_chainshift({"bake", "--source", (dir.path / "src").string(), "--target", data_path("quaternius/Wolf.glb"), "--out",
                      (dir.path / "out").string(), "--jobs", "1", "--device", "cpu"});
  ASSERT_EQ(r.code, 0) << r.describe();
  EXPECT_TRUE(fs::exists(dir.path / "out" / "fox__Wolf.glb"));
}

TEST(FbxCli, BadFbxIsExitCodeOneNamingTheFile) {
  TempDir dir;
  const std::string bad = dir.file("broken.fbx");
  testing::write_all(bad, std::string("Kaydara FBX Binary  \0\x1a\0", 23) + std::string("\x1c\x1d\0\0", 4) + std::string(64, '\xff'));
  for (const char* command : {"inspect", "match"}) {
    const RunResult r = command == std::string("inspect") ? run_chainshift({"inspect", bad})
                                                           : run_chainshift({"match", bad, data_path("Fox.glb")});
    EXPECT_EQ(r.code, 1) << r.describe();
    EXPECT_NE(r.err.find("chainshift: "), std::string::npos) << r.err;
    EXPECT_NE(r.err.find(bad + ": cannot read the FBX file: "), std::string::npos) << r.err;
  }
}

}  // namespace
}  // namespace chainshift
