// The fuzz seed corpora (tests/fuzz/corpus, cut by tests/fuzz/make_corpus.py) load: a seed that
// failed early would only fuzz the first check. Every seed is read by the reader its harness feeds.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;

// The seeds of one harness, sorted.
std::vector<std::string> seeds(const std::string& reader) {
  const fs::path folder = fs::path(CHAINSHIFT_TEST_DATA_DIR) / ".." / "fuzz" / "corpus" / reader;
  std::vector<std::string> files;
  for (const auto& e : fs::directory_iterator(folder)) files.push_back(e.path().string());
  std::sort(files.begin(), files.end());
  return files;
}

TEST(FuzzCorpus, EveryCharacterSeedLoads) {
  for (const std::string reader : {"bvh", "glb", "gltf"}) {
    const std::vector<std::string> files = seeds(reader);
    EXPECT_GE(files.size(), 3u) << reader;
    for (const std::string& file : files) {
      const Result<Character> r = reader == "bvh" ? io::read_bvh(file) : io::read_gltf(file);
      ASSERT_TRUE(r.ok()) << file << ": " << r.error().what();
      EXPECT_GT(r.value().skeleton.joint_count(), 10) << file;
      ASSERT_FALSE(r.value().clips.empty()) << file << ": a seed without a clip leaves the clip code unfuzzed";
      EXPECT_GE(r.value().clips[0].frame_times.size(), 2u) << file;
    }
  }
}

// The FBX seeds (tests/fuzz/make_fbx_corpus.py): binary and ASCII, each under run.sh's -max_len, each
// with a skeleton and a clip; one has a skin (clusters), one is in centimetres with +Z up.
TEST(FuzzCorpus, EveryFbxSeedLoads) {
  const std::vector<std::string> files = seeds("fbx");
  EXPECT_GE(files.size(), 4u);
  int ascii = 0, binary = 0, skinned = 0, centimetres = 0;
  for (const std::string& file : files) {
    EXPECT_LE(fs::file_size(file), 65536u) << file << ": over tests/fuzz/run.sh's -max_len";
    const Result<Character> r = io::read_fbx(file);
    ASSERT_TRUE(r.ok()) << file << ": " << r.error().what();
    const Character& c = r.value();
    EXPECT_GT(c.skeleton.joint_count(), 10) << file;
    ASSERT_FALSE(c.clips.empty()) << file << ": a seed without a clip leaves the take code unfuzzed";
    EXPECT_GE(c.clips[0].frame_times.size(), 2u) << file;
    std::string notes;
    for (const std::string& n : c.notes) notes += n + "\n";
    ascii += notes.find("FBX ASCII") != std::string::npos;
    binary += notes.find("FBX binary") != std::string::npos;
    centimetres += notes.find("1 file unit = 1 cm") != std::string::npos;
    skinned += std::count(c.skeleton.deforms.begin(), c.skeleton.deforms.end(), std::uint8_t{1}) > 0;
  }
  EXPECT_GE(ascii, 1);
  EXPECT_GE(binary, 1);
  EXPECT_GE(skinned, 1);
  EXPECT_GE(centimetres, 1);
}

TEST(FuzzCorpus, EveryJsonSeedLoads) {
  for (const std::string& file : seeds("settings")) {
    const Result<RetargetSettings> r = io::read_settings(file);
    EXPECT_TRUE(r.ok()) << file << ": " << r.error().what();
  }
  // fuzz_mapping reads its bytes as a mapping between two copies of its rig, and as an armature file.
  const Character character = io::read_bvh(seeds("bvh")[0]).take();  // CHAINSHIFT_FUZZ_RIG
  ASSERT_EQ(fs::path(seeds("bvh")[0]).filename(), "cesiumman_walk_3frames.bvh");
  const Rig rig = make_rig(character).take();
  int mappings = 0, armatures = 0;
  for (const std::string& file : seeds("mapping")) {
    Rig source = rig, target = rig;
    mappings += io::read_mapping(file, source, target).ok();
    armatures += io::read_armature_file(file).ok();
  }
  EXPECT_GE(mappings, 1);
  EXPECT_GE(armatures, 1);
  // fuzz_armature's seeds read, and their edits build a rig on the same BVH seed.
  const std::vector<std::string> edits = seeds("armature");
  EXPECT_GE(edits.size(), 4u);
  for (const std::string& file : edits) {
    const Result<ArmatureEdits> e = io::read_armature_file(file);
    ASSERT_TRUE(e.ok()) << file << ": " << e.error().what();
    ArmatureOptions options;
    options.edits = e.value();
    const Result<Rig> edited = make_rig(character, options);
    EXPECT_TRUE(edited.ok()) << file << ": " << edited.error().what();
  }
}

}  // namespace
}  // namespace chainshift
