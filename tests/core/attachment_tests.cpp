// Offsets that are not bones (issue 11 item 4): a limb whose parent joint is far away is imitated as
// a rigid attachment. The rigs are made from rigify_human.glb by tests/data/make_offset_rigs.py:
// its thighs hung from a new root at the floor (0.9 m below them), and a copy of that with every
// joint renamed j00 ... j67 and the legs 15 % longer, the arms 10 % shorter.
#include <gtest/gtest.h>

#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "../loaded_rig.h"
#include "../test_util.h"
#include "chainshift/device.h"
#include "chainshift/metrics.h"
#include "chainshift/retarget.h"

namespace chainshift {
namespace {

using testing::data_path;

// The retarget a user gets: default settings, the clip's contacts (planting on).
DenseClip retarget_default(const testing::Loaded& s, const testing::Loaded& t, ChainMapping* mapping = nullptr) {
  const ChainMapping m = match_chains(s.rig, t.rig);
  if (mapping) *mapping = m;
  const ClipWork work = prepare_clip(s.rig, t.rig, m, {}, s.character.clips[0], "source", "target").take();
  return retarget_clip(work.plan, work.frames, 0, &work.contacts).take();
}

// new name -> rigify_human name
std::map<std::string, std::string> renamed_names() {
  std::ifstream in(data_path("rigify_renamed_long_legs.names.json"));
  return nlohmann::json::parse(in).get<std::map<std::string, std::string>>();
}

TEST(Attachments, ThighsUnderAFloorRootHangFromThePelvis) {
  const auto floor = testing::load("rigify_floor_thighs.glb");
  const Skeleton& s = floor->character.skeleton;
  const Armature& arm = floor->rig.armature;
  EXPECT_EQ(s.names[arm.pelvis], "spine");
  ASSERT_EQ(arm.attach_parent.size(), static_cast<size_t>(s.joint_count()));
  for (int j = 0; j < s.joint_count(); ++j) {
    const bool thigh = s.names[j] == "thigh.L" || s.names[j] == "thigh.R";
    EXPECT_EQ(arm.attach_parent[j], thigh ? s.find("spine") : -1) << s.names[j];
  }
  // No bundled character has an attachment (their long offsets are bones, or IK controls).
  for (const char* file : {"rigify_human.glb", "cmu_01_01.bvh", "RobotExpressive.glb", "Fox.glb", "quaternius/Wolf.glb",
                           "quaternius/Apatosaurus.glb", "quaternius/Trex.glb", "quaternius/George.glb"}) {
    const auto other = testing::load(file);
    for (int a : other->rig.armature.attach_parent) EXPECT_LT(a, 0) << file;
  }
}

TEST(Attachments, FloorRootRigRetargetsExactlyLikeTheOriginal) {
  const auto cmu = testing::load("cmu_01_01.bvh");
  const auto original = testing::load("rigify_human.glb");
  const auto floor = testing::load("rigify_floor_thighs.glb");
  ChainMapping mo, mf;
  const DenseClip a = retarget_default(*cmu, *original, &mo);
  const DenseClip b = retarget_default(*cmu, *floor, &mf);
  // The same source chain for every limb (the root chain is named after its first joint: `root`).
  const Armature &ao = original->rig.armature, &af = floor->rig.armature;
  for (size_t t = 1; t < ao.chains.size(); ++t) {
    const int u = af.find_chain(ao.chains[t].name);
    ASSERT_GE(u, 0) << ao.chains[t].name;
    const int so = mo.pairs[t].source_chain, sf = mf.pairs[u].source_chain;
    EXPECT_EQ(so >= 0 ? cmu->rig.armature.chains[so].name : "-", sf >= 0 ? cmu->rig.armature.chains[sf].name : "-") << ao.chains[t].name;
  }
  // Every joint of the original where the retarget onto the original puts it, on every frame.
  const Skeleton &so = original->character.skeleton, &sf = floor->character.skeleton;
  const std::vector<glm::mat4> wo = world_transforms(so, a), wf = world_transforms(sf, b);
  ASSERT_EQ(a.frames, b.frames);
  const float h = original->rig.frame.height;
  float worst = 0.0f;
  for (int j = 0; j < so.joint_count(); ++j) {
    const int k = sf.find(so.names[j]);
    ASSERT_GE(k, 0) << so.names[j];
    for (int f = 0; f < a.frames; ++f)
      worst = std::max(worst, glm::length(glm::vec3(wo[static_cast<size_t>(f) * so.joint_count() + j][3]) -
                                          glm::vec3(wf[static_cast<size_t>(f) * sf.joint_count() + k][3])));
  }
  std::printf("floor-root rig against the original: worst joint distance %.2e of height over %d frames\n", worst / h, a.frames);
  EXPECT_LE(worst, 1e-4f * h);
}

TEST(Attachments, RenamedLongLeggedCopyMatchesAndFollowsTheSource) {
  const auto cmu = testing::load("cmu_01_01.bvh");
  const auto original = testing::load("rigify_human.glb");
  const auto copy = testing::load("rigify_renamed_long_legs.glb");
  const std::map<std::string, std::string> names = renamed_names();
  ChainMapping mo, mc;
  const DenseClip a = retarget_default(*cmu, *original, &mo);
  const DenseClip b = retarget_default(*cmu, *copy, &mc);
  // Chains correspond joint for joint, and each takes the same source chain as on the original.
  const Skeleton &so = original->character.skeleton, &sc = copy->character.skeleton;
  const Armature &ao = original->rig.armature, &ac = copy->rig.armature;
  ASSERT_EQ(ao.chains.size(), ac.chains.size());
  for (size_t t = 1; t < ac.chains.size(); ++t) {
    const std::string first = names.at(sc.names[ac.chains[t].joints[0]]);
    int u = -1;
    for (size_t k = 0; k < ao.chains.size(); ++k)
      if (so.names[ao.chains[k].joints[0]] == first) u = static_cast<int>(k);
    ASSERT_GE(u, 0) << first;
    ASSERT_EQ(ao.chains[u].joints.size(), ac.chains[t].joints.size()) << first;
    const int s1 = mo.pairs[u].source_chain, s2 = mc.pairs[t].source_chain;
    EXPECT_EQ(s1 >= 0 ? cmu->rig.armature.chains[s1].name : "-", s2 >= 0 ? cmu->rig.armature.chains[s2].name : "-") << first;
  }
  // Limb directions follow the source's as closely as on the original.
  std::ifstream in(data_path("limb_segments.json"));
  const nlohmann::json all = nlohmann::json::parse(in);
  std::map<std::string, std::string> back;  // rigify name -> new name
  for (const auto& [n, o] : names) back[o] = n;
  std::vector<SegmentLabel> source_labels, original_labels, copy_labels;
  for (const auto& [name, pair] : all.at("cmu_01_01.bvh").items()) source_labels.push_back({name, pair[0], pair[1]});
  for (const auto& [name, pair] : all.at("rigify_human.glb").items()) {
    original_labels.push_back({name, pair[0], pair[1]});
    copy_labels.push_back({name, back.at(pair[0]), back.at(pair[1])});
  }
  const DenseClip frames = sample_dense(cmu->character.skeleton, cmu->character.clips[0]);
  const std::vector<glm::mat4> sw = world_transforms(cmu->character.skeleton, frames);
  const DirectionReport ro = limb_direction_errors(cmu->rig, sw, source_labels, original->rig, world_transforms(so, a), original_labels, a.frames).take();
  const DirectionReport rc = limb_direction_errors(cmu->rig, sw, source_labels, copy->rig, world_transforms(sc, b), copy_labels, b.frames).take();
  std::printf("limb directions, mean / p95 deg: original %.2f / %.2f, renamed long-legged copy %.2f / %.2f\n", ro.mean_deg,
              ro.p95_deg, rc.mean_deg, rc.p95_deg);
  for (size_t k = 0; k < rc.segments.size(); ++k)
    std::printf("  %s %.2f / %.2f (original %.2f / %.2f)\n", rc.segments[k].name.c_str(), rc.segments[k].mean_deg, rc.segments[k].p95_deg,
                ro.segments[k].mean_deg, ro.segments[k].p95_deg);
  EXPECT_LE(rc.mean_deg, 2.0f);
  EXPECT_LE(rc.p95_deg, 10.0f);
  EXPECT_LE(rc.mean_deg, ro.mean_deg + 0.5f);
}

}  // namespace
}  // namespace chainshift
