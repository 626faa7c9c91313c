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
}

}  // namespace
}  // namespace chainshift
