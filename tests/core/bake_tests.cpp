// docs/method.md §7.4 (the retargeted motion does not depend on the source's placement, axes, units or
// joint names) and §7.10 (a baked clip re-imported plays the same poses at the same times).
#include <gtest/gtest.h>

#include "../retarget_util.h"
#include "../test_util.h"
#include "chainshift/io.h"
#include "chainshift/retarget.h"
#include "rig_transforms.h"

namespace chainshift {
namespace {

using testing::data_path;

// World joint positions of cmu_01_01 (every 20th frame) retargeted onto `target_file`.
std::vector<glm::mat4> retarget_cmu(const Character& source, const CanonicalOptions& source_options, const Character& target) {
  const Rig rs = make_rig(source, {}, source_options).take(), rt = make_rig(target).take();
  const ChainMapping m = match_chains(rs, rt);
  const RetargetSettings st;
  const Clip& clip = source.clips[0];
  std::vector<float> times;
  for (size_t k = 0; k < clip.frame_times.size(); k += 20) times.push_back(clip.frame_times[k]);
  const RetargetPlan plan = compile_plan(rs, rt, m, st, &clip).take();
  return world_transforms(target.skeleton, testing::retarget_with(plan, st, sample_dense(source.skeleton, clip, times)));
}

float worst_distance(const std::vector<glm::mat4>& a, const std::vector<glm::mat4>& b) {
  float worst = 0.0f;
  for (size_t k = 0; k < a.size(); ++k) worst = std::max(worst, glm::length(glm::vec3(a[k][3]) - glm::vec3(b[k][3])));
  return worst;
}

TEST(RetargetInvariance, SourceTurnedZUpScaledOrRenamedGivesTheSameTarget) {
  const Character source = io::load_character(data_path("cmu_01_01.bvh")).take();
  for (const char* target_file : {"rigify_human.glb", "RobotExpressive.glb"}) {
    const Character target = io::load_character(data_path(target_file)).take();
    const float height = rest_height(target.skeleton);
    const auto base = retarget_cmu(source, {}, target);
    struct Variant {
      const char* name;
      Character character;
      CanonicalOptions options;
    };
    CanonicalOptions z_up;
    z_up.up = glm::vec3(0, 0, 1);
    std::vector<Variant> variants;
    variants.push_back({"turned 90 degrees", testing::with_world_transform(source, testing::rotation_about({0, 1, 0}, 90.0f)), {}});
    variants.push_back({"turned 180 degrees", testing::with_world_transform(source, testing::rotation_about({0, 1, 0}, 180.0f)), {}});
    variants.push_back({"Z-up", testing::with_world_transform(source, testing::y_up_to_z_up()), z_up});
    variants.push_back({"scaled x100", testing::with_world_transform(source, testing::uniform_scale(100.0f)), {}});
    variants.push_back({"renamed and reordered", testing::renamed_and_reordered(source).character, {}});
    for (const Variant& v : variants) {
      const float worst = worst_distance(base, retarget_cmu(v.character, v.options, target));
      EXPECT_LE(worst, 1e-4f * height) << target_file << ", source " << v.name << ": " << worst / height << " of height";
    }
  }
}

TEST(Bake, ReimportedClipPlaysTheBakedPosesAtTheSameTimes) {
  const Character source = io::load_character(data_path("cmu_01_01.bvh")).take();
  for (const char* target_file : {"rigify_human.glb", "cesiumman/CesiumMan.gltf"}) {
    const Character target = io::load_character(data_path(target_file)).take();
    const Rig rs = make_rig(source).take(), rt = make_rig(target).take();
    const ChainMapping m = match_chains(rs, rt);
    const RetargetSettings st;
    const Clip& clip = source.clips[0];
    const RetargetPlan plan = compile_plan(rs, rt, m, st, &clip).take();
    const DenseClip out = testing::retarget_with(plan, st, sample_dense(source.skeleton, clip));
    const Clip baked = clip_from_dense(target.skeleton, clip.name, out);
    testing::TempDir dir;
    for (const char* ext : {".glb", ".gltf"}) {
      const std::string file = dir.file(std::string("baked") + ext);
      ASSERT_TRUE(io::write_gltf(target, std::vector<Clip>{baked}, file).ok());
      const Character back = io::load_character(file).take();
      const int k = back.find_clip(clip.name);
      ASSERT_GE(k, 0) << file;
      EXPECT_EQ(back.clips.size(), target.clips.size() + 1);
      const Clip& again = back.clips[k];
      EXPECT_NEAR(again.duration, clip.frame_times.back(), 1e-5f);
      ASSERT_EQ(again.frame_times.size(), clip.frame_times.size());
      for (size_t f = 0; f < clip.frame_times.size(); f += 97) EXPECT_NEAR(again.frame_times[f], clip.frame_times[f], 1e-6f);
      const DenseClip replay = sample_dense(back.skeleton, again, out.times);
      const float worst = worst_distance(world_transforms(target.skeleton, out), world_transforms(back.skeleton, replay));
      EXPECT_LE(worst, 1e-5f * rest_height(target.skeleton)) << file;
    }
  }
}

}  // namespace
}  // namespace chainshift
