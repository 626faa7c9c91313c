// The one-pass .glb writer (write_glb, src/io/gltf_writer.cpp) against tinygltf's own
// WriteGltfSceneToStream on the same document, byte for byte: every bundled glTF file as read, and
// with a retargeted clip appended through write_gltf (whose output is read back and written again).
// A tinygltf upgrade that changes its serialisation fails here, not in a user's files.
#include <gtest/gtest.h>

#include <filesystem>
#include <memory>
#include <sstream>
#include <string>

#include "../test_files.h"
#include "chainshift/io.h"
#include "chainshift/retarget.h"
#include "gltf_internal.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using testing::read_all;
using testing::TempDir;

// What write_gltf wrote through tinygltf before write_glb: the whole file in a string stream.
std::string tinygltf_glb(const tinygltf::Model& m) {
  tinygltf::TinyGLTF writer;
  writer.SetImageWriter([](const std::string*, const std::string*, const tinygltf::Image*, bool, std::string*, void*) { return false; },
                        nullptr);
  std::ostringstream out;
  EXPECT_TRUE(writer.WriteGltfSceneToStream(&m, out, /*prettyPrint=*/false, /*writeBinary=*/true));
  return out.str();
}

void expect_same_bytes(const tinygltf::Model& m, const fs::path& file, const std::string& what) {
  ASSERT_TRUE(io::write_glb(m, file)) << what;
  const std::string ours = read_all(file.string()), theirs = tinygltf_glb(m);
  ASSERT_EQ(ours.size(), theirs.size()) << what;
  EXPECT_TRUE(ours == theirs) << what << ": the bytes differ";
}

const tinygltf::Model& model_of(const Character& c) { return std::static_pointer_cast<const io::GltfAsset>(c.asset)->model; }

TEST(GlbWriter, WritesTinygltfsBytesForEveryBundledFile) {
  const TempDir dir;
  const std::string data = CHAINSHIFT_TEST_DATA_DIR;
  int files = 0;
  for (const char* name : {"Fox.glb", "RobotExpressive.glb", "KayKit_Rig_Medium_MovementBasic.glb", "rigify_human.glb",
                           "rigify_basic_human_tpose_cm.glb", "quaternius/Wolf.glb", "cesiumman/CesiumMan.gltf",
                           "kaykit_mannequin/manny_med_mod.gltf"}) {
    const Character c = io::read_gltf(data + "/" + name).take();
    ASSERT_TRUE(c.asset) << name;
    expect_same_bytes(model_of(c), dir.path / "out.glb", name);
    ++files;
  }
  EXPECT_EQ(files, 8);
}

TEST(GlbWriter, WritesTinygltfsBytesWithARetargetedClip) {
  const TempDir dir;
  const std::string data = CHAINSHIFT_TEST_DATA_DIR;
  for (const char* target_name : {"RobotExpressive.glb", "cesiumman/CesiumMan.gltf"}) {
    const Character target = io::read_gltf(data + "/" + target_name).take();
    // A copy of the target's first clip under a new name: a document with a new animation, and for
    // CesiumMan merged buffers and an embedded image.
    ASSERT_FALSE(target.clips.empty()) << target_name;
    Clip clip = target.clips.front();
    clip.name = "appended";
    const fs::path out = dir.path / "with_clip.glb";
    ASSERT_TRUE(io::write_gltf(target, std::span<const Clip>(&clip, 1), out.string()).ok()) << target_name;
    const Character written = io::read_gltf(out.string()).take();
    ASSERT_GT(written.clips.size(), target.clips.size()) << target_name;
    expect_same_bytes(model_of(written), dir.path / "again.glb", std::string(target_name) + " with a clip");
    EXPECT_EQ(read_all(out.string()), read_all((dir.path / "again.glb").string())) << target_name << ": not a fixed point";
  }
}

}  // namespace
}  // namespace chainshift
