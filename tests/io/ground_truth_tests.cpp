// The same motion in two formats: the BVH copies of CesiumMan's walk and the Fox's run, made by a
// Blender export from the glTF files, must give the glTF's world joint positions.
#include <gtest/gtest.h>

#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

using testing::data_path;

TEST(GroundTruth, CesiumManBvhFrameKEqualsGltfAtKPlusOneOver24) {
  const Character gltf = io::read_gltf(data_path("cesiumman/CesiumMan.gltf")).take();
  const Character bvh = io::read_bvh(data_path("cesiumman_walk.bvh")).take();
  const auto pairs = testing::joints_by_name(bvh.skeleton, gltf.skeleton);
  ASSERT_EQ(pairs.size(), 19u);
  const DenseClip b = sample_dense(bvh.skeleton, bvh.clips[0]);
  ASSERT_EQ(b.frames, 48);
  std::vector<float> times(48);
  for (int k = 0; k < 48; ++k) times[k] = (k + 1) / 24.0f;
  const DenseClip g = sample_dense(gltf.skeleton, gltf.clips[0], times);
  const auto pb = testing::world_positions(bvh.skeleton, b);
  const auto pg = testing::world_positions(gltf.skeleton, g);
  const float height = rest_height(gltf.skeleton);
  float worst = 0.0f;
  for (int k = 0; k < 48; ++k) {
    // The BVH is in centimetres, the glTF in metres.
    const float d = testing::max_distance(pb[k], pg[k], pairs, 100.0f) / 100.0f;
    worst = std::max(worst, d / height);
    EXPECT_LE(d, 1e-5f * height) << "frame " << k;
  }
  std::printf("CesiumMan BVH vs glTF: worst joint distance %.3g of height\n", worst);
}

TEST(GroundTruth, FoxRunBvhEqualsGltfOnKeyTimesAndSlerpDiffersBetweenThem) {
  const Character gltf = io::read_gltf(data_path("Fox.glb")).take();
  const Character bvh = io::read_bvh(data_path("fox_run.bvh")).take();
  const int run = gltf.find_clip("Run");
  ASSERT_GE(run, 0);
  const auto pairs = testing::joints_by_name(bvh.skeleton, gltf.skeleton);
  ASSERT_EQ(pairs.size(), 24u);
  const DenseClip b = sample_dense(bvh.skeleton, bvh.clips[0]);
  ASSERT_EQ(b.frames, 29);
  std::vector<float> times(b.frames);
  for (int k = 0; k < b.frames; ++k) times[k] = k / 24.0f;
  const DenseClip g = sample_dense(gltf.skeleton, gltf.clips[run], times);
  const auto pb = testing::world_positions(bvh.skeleton, b);
  const auto pg = testing::world_positions(gltf.skeleton, g);
  const float height = rest_height(gltf.skeleton);
  const std::vector<float>& keys = gltf.clips[run].frame_times;
  int on_keys = 0, between = 0;
  float worst_on = 0.0f, worst_between = 0.0f;
  for (int k = 0; k < b.frames; ++k) {
    const float d = testing::max_distance(pb[k], pg[k], pairs) / height;
    const bool at_key = std::any_of(keys.begin(), keys.end(), [&](float t) { return std::abs(t - times[k]) < 1e-4f; });
    if (at_key) {
      ++on_keys;
      worst_on = std::max(worst_on, d);
      EXPECT_LE(d, 1e-5f) << "frame " << k << " (on a key)";
    } else if (times[k] <= keys.back()) {
      ++between;
      worst_between = std::max(worst_between, d);
    }
  }
  std::printf("Fox Run BVH vs glTF: %d frames on keys (worst %.3g of height), %d between keys (worst %.3g)\n", on_keys,
              worst_on, between, worst_between);
  EXPECT_EQ(on_keys, 17);  // Run has 25 keys over 1.16 s; 17 of them fall on the BVH frame times
  ASSERT_GE(between, 1);
  // The exporter interpolated quaternion components linearly between keys; glTF requires slerp.
  EXPECT_GT(worst_between, 1e-3f);
  EXPECT_LT(worst_between, 8e-3f);
}

}  // namespace
}  // namespace chainshift
