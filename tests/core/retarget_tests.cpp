// The CPU retargeter on the bundled data: identity, the same motion in two formats, chain scaling,
// bind-frame independence, joint indexing on real topologies, and the real pairs with numbers.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <random>

#include <nlohmann/json.hpp>

#include "../retarget_util.h"
#include "../test_util.h"
#include "chainshift/io.h"
#include "chainshift/metrics.h"
#include "chainshift/retarget.h"
#include "../loaded_rig.h"

namespace chainshift {
namespace {

using testing::data_path;

using testing::load;
using testing::Loaded;

// ---- docs/method.md §7.3: identity ----

TEST(RetargetIdentity, EveryBundledClipOntoItsOwnCharacterReproducesIt) {
  const std::vector<std::pair<std::string, std::string>> files = {
      {"Fox.glb", ""}, {"RobotExpressive.glb", ""}, {"cesiumman/CesiumMan.gltf", ""}, {"rigify_human.glb", ""},
      {"rigify_basic_human_tpose_cm.glb", ""}, {"cmu_01_01.bvh", ""}, {"cesiumman_walk.bvh", ""}, {"fox_run.bvh", ""},
      {"KayKit_Rig_Medium_MovementBasic.glb", "kaykit_mannequin/manny_med_mod.gltf"}};
  for (const auto& [file, reference] : files) {
    const auto c = load(file, reference);
    const Skeleton& s = c->character.skeleton;
    const ChainMapping m = match_chains(c->rig, c->rig);
    const RetargetSettings settings;
    const float height = rest_height(s);
    for (const Clip& clip : c->character.clips) {
      const RetargetPlan plan = compile_plan(c->rig, c->rig, m, settings, &clip).take();
      const DenseClip src = sample_dense(s, clip);
      const DenseClip out = testing::retarget_with(plan, settings, src);
      const auto ws = world_transforms(s, src), wo = world_transforms(s, out);
      float worst = 0.0f;
      for (int f = 0; f < src.frames; ++f)
        for (int j = 0; j < s.joint_count(); ++j) {
          // Control bones deform nothing and sit at their bind (rest) transform by definition;
          // IK-style control joints follow their limb rigidly, as docs/method.md §2 requires.
          if (c->rig.armature.control_bone[j] || c->rig.armature.control_attach[j] >= 0) continue;
          worst = std::max(worst, glm::length(glm::vec3(ws[f * s.joint_count() + j][3]) - glm::vec3(wo[f * s.joint_count() + j][3])));
        }
      EXPECT_LE(worst, 1e-5f * height) << file << " clip " << clip.name << ": " << worst / height << " of height";
    }
  }
}

// ---- Same motion, two formats ----

TEST(RetargetSameMotion, CesiumManBvhOntoCesiumManGltfReproducesItsWalk) {
  const auto src = load("cesiumman_walk.bvh");
  const auto dst = load("cesiumman/CesiumMan.gltf");
  const ChainMapping m = match_chains(src->rig, dst->rig);
  const RetargetSettings settings;
  const Clip& clip = src->character.clips[0];
  const RetargetPlan plan = compile_plan(src->rig, dst->rig, m, settings, &clip).take();
  const DenseClip out = testing::retarget_with(plan, settings, sample_dense(src->character.skeleton, clip));
  std::vector<float> times(out.frames);
  for (int k = 0; k < out.frames; ++k) times[k] = (k + 1) / 24.0f;
  const Skeleton& ts = dst->character.skeleton;
  const DenseClip truth = sample_dense(ts, dst->character.clips[0], times);
  const auto wo = world_transforms(ts, out), wt = world_transforms(ts, truth);
  const float height = rest_height(ts);
  float worst = 0.0f;
  for (int f = 0; f < out.frames; ++f)
    for (int j = 0; j < ts.joint_count(); ++j)
      worst = std::max(worst, glm::length(glm::vec3(wo[f * ts.joint_count() + j][3]) - glm::vec3(wt[f * ts.joint_count() + j][3])));
  std::printf("cesiumman_walk.bvh -> CesiumMan.gltf: worst %.3g of height over %d frames\n", worst / height, out.frames);
  EXPECT_LE(worst, 1e-4f * height);
}

TEST(RetargetSameMotion, FoxRunBvhOntoFoxReproducesRunOnItsKeyTimes) {
  const auto src = load("fox_run.bvh");
  const auto dst = load("Fox.glb");
  const ChainMapping m = match_chains(src->rig, dst->rig);
  const RetargetSettings settings;
  const Clip& clip = src->character.clips[0];
  const RetargetPlan plan = compile_plan(src->rig, dst->rig, m, settings, &clip).take();
  const DenseClip out = testing::retarget_with(plan, settings, sample_dense(src->character.skeleton, clip));
  const Skeleton& ts = dst->character.skeleton;
  const Clip& run = dst->character.clips[dst->character.find_clip("Run")];
  std::vector<float> times(out.frames);
  for (int k = 0; k < out.frames; ++k) times[k] = k / 24.0f;
  const DenseClip truth = sample_dense(ts, run, times);
  const auto wo = world_transforms(ts, out), wt = world_transforms(ts, truth);
  const float height = rest_height(ts);
  int checked = 0;
  float worst = 0.0f;
  for (int f = 0; f < out.frames; ++f) {
    if (std::none_of(run.frame_times.begin(), run.frame_times.end(), [&](float t) { return std::abs(t - times[f]) < 1e-4f; }))
      continue;
    ++checked;
    for (int j = 0; j < ts.joint_count(); ++j)
      worst = std::max(worst, glm::length(glm::vec3(wo[f * ts.joint_count() + j][3]) - glm::vec3(wt[f * ts.joint_count() + j][3])));
  }
  std::printf("fox_run.bvh -> Fox.glb Run: worst %.3g of height on %d key frames\n", worst / height, checked);
  EXPECT_EQ(checked, 17);
  EXPECT_LE(worst, 1e-4f * height);
}

// ---- docs/method.md §7.7: chain scaling ----

// A symmetric stick figure, 2 units tall, with arms of length `arm` along +-X.
Character stick_figure(float arm) {
  Character c;
  c.path = "stick";
  Skeleton& s = c.skeleton;
  struct J {
    const char* name;
    int parent;
    glm::vec3 p;
  };
  const float h = arm / 2;
  const std::vector<J> joints = {
      {"hips", -1, {0, 1, 0}},          {"spine", 0, {0, 1.5f, 0}},          {"head", 1, {0, 2, 0}},
      {"arm.L", 1, {0.1f, 1.5f, 0}},    {"elbow.L", 3, {0.1f + h, 1.5f, 0}}, {"hand.L", 4, {0.1f + arm, 1.5f, 0}},
      {"arm.R", 1, {-0.1f, 1.5f, 0}},   {"elbow.R", 6, {-0.1f - h, 1.5f, 0}}, {"hand.R", 7, {-0.1f - arm, 1.5f, 0}},
      {"leg.L", 0, {0.1f, 1, 0}},       {"knee.L", 9, {0.1f, 0.5f, 0.02f}},  {"foot.L", 10, {0.1f, 0, 0}},
      {"leg.R", 0, {-0.1f, 1, 0}},      {"knee.R", 12, {-0.1f, 0.5f, 0.02f}}, {"foot.R", 13, {-0.1f, 0, 0}}};
  for (const J& j : joints) {
    s.names.push_back(j.name);
    s.parents.push_back(j.parent);
    Transform t;
    t.translation = j.parent < 0 ? j.p : j.p - joints[j.parent].p;
    s.rest_local.push_back(t);
    s.node_local.push_back(t);
    s.bind_world.push_back(glm::translate(glm::mat4(1.0f), j.p));
    s.offset.push_back(glm::translate(glm::mat4(1.0f), -j.p));
    s.deforms.push_back(1);
    s.end_site.push_back(0);
  }
  return c;
}

TEST(ChainScaling, OffsetsScaleByOneMinusDTimesTheLengthRatio) {
  const Character source = stick_figure(2.0f), target = stick_figure(1.0f);
  CanonicalOptions co;
  co.forward = glm::vec3(0, 0, 1);
  const Rig rs = make_rig(source, {}, co).take(), rt = make_rig(target, {}, co).take();
  const ChainMapping m = match_chains(rs, rt);
  const int arm_s = rs.armature.find_chain("arm.L"), arm_t = rt.armature.find_chain("arm.L");
  ASSERT_EQ(m.pairs[arm_t].source_chain, arm_s);
  ASSERT_FLOAT_EQ(rs.armature.chains[arm_s].length, 2.0f);
  ASSERT_FLOAT_EQ(rt.armature.chains[arm_t].length, 1.0f);
  // Bend the source elbow so the hand sits 0.8 from the arm root (reachable for every d).
  std::vector<Transform> pose = source.skeleton.node_local;
  const float bend = std::acos((0.64f - 2.0f) / 2.0f);
  pose[4].rotation = glm::angleAxis(bend, glm::vec3(0, 0, 1));
  DenseClip frames;
  frames.frames = 1;
  frames.joints = source.skeleton.joint_count();
  frames.times = {0.0f};
  frames.local = pose;
  frames.ancestor_world = {glm::mat4(1.0f)};
  const auto sw = world_transforms(source.skeleton, frames);
  const glm::vec3 source_offset = glm::vec3(sw[5][3]) - glm::vec3(sw[3][3]);
  ASSERT_NEAR(glm::length(source_offset), 0.8f, 1e-5f);
  for (const auto& [d, factor] : std::vector<std::pair<float, float>>{{0.0f, 1.0f}, {0.5f, 0.75f}, {1.0f, 0.5f}}) {
    RetargetSettings st;
    st.defaults.ik = IkMode::kOff;
    ChainSettings arm;
    arm.ik = IkMode::kOn;
    arm.d = d;
    arm.anchor = Anchor::kRelative;  // the method's goal (the default, contact, keeps the imitated pose)
    arm.iterations = 64;
    st.chains["arm.L"] = arm;
    const RetargetPlan plan = compile_plan(rs, rt, m, st).take();
    const DenseClip out = testing::retarget_with(plan, st, frames, 1);
    const auto tw = world_transforms(target.skeleton, out);
    const glm::vec3 offset = glm::vec3(tw[5][3]) - glm::vec3(tw[3][3]);
    EXPECT_NEAR(glm::length(offset), 0.8f * factor, 1e-4f * 2.0f) << "d = " << d;
    EXPECT_GT(glm::dot(glm::normalize(offset), glm::normalize(source_offset)), 1.0f - 1e-5f) << "d = " << d;
    // Bone lengths kept.
    EXPECT_NEAR(glm::length(glm::vec3(tw[4][3]) - glm::vec3(tw[3][3])), 0.5f, 1e-5f);
    EXPECT_NEAR(glm::length(glm::vec3(tw[5][3]) - glm::vec3(tw[4][3])), 0.5f, 1e-5f);
  }
}

// ---- docs/method.md §7.5: the target's bind frames do not matter ----

TEST(RetargetBindFrames, RotatedJointFramesGiveTheSameWorldBoneDirections) {
  const auto src = load("cmu_01_01.bvh");
  const auto dst = load("cesiumman/CesiumMan.gltf");
  Character rotated = dst->character;
  Skeleton& s = rotated.skeleton;
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int j = 0; j < s.joint_count(); ++j) {
    const glm::vec3 axis = glm::normalize(glm::vec3(u(rng), u(rng), u(rng)) + glm::vec3(0, 0, 1e-3f));
    s.bind_world[j] = s.bind_world[j] * glm::mat4_cast(glm::angleAxis(3.0f * u(rng), axis));
    s.offset[j] = glm::inverse(s.bind_world[j]);
  }
  for (int j = 0; j < s.joint_count(); ++j) {
    const glm::mat4 parent = s.parents[j] >= 0 ? s.bind_world[s.parents[j]] : s.ancestor_world;
    s.rest_local[j] = Transform::from_matrix(glm::inverse(parent) * s.bind_world[j]);
    s.node_local[j] = s.rest_local[j];
  }
  rotated.clips.clear();
  const Rig rr = make_rig(rotated).take();
  const Clip& clip = src->character.clips[0];
  const DenseClip frames = sample_dense_at_rate(src->character.skeleton, clip, 10.0f);
  const RetargetSettings st;
  auto run = [&](const Rig& target) {
    const ChainMapping m = match_chains(src->rig, target);
    const RetargetPlan plan = compile_plan(src->rig, target, m, st, &clip).take();
    return world_transforms(*target.skeleton, testing::retarget_with(plan, st, frames));
  };
  const auto a = run(dst->rig), b = run(rr);
  const float height = rest_height(s);
  float worst = 0.0f;
  for (size_t k = 0; k < a.size(); ++k) worst = std::max(worst, glm::length(glm::vec3(a[k][3]) - glm::vec3(b[k][3])));
  EXPECT_LE(worst, 1e-4f * height) << worst / height << " of height";
}

// ---- docs/method.md §7.6: joint indexing on the real topologies ----

std::vector<std::pair<std::string, std::string>> pairing_names(const Loaded& s, const std::string& sc, const Loaded& t,
                                                               const std::string& tc) {
  const JointPairing jp = pair_joints(s.rig, s.rig.armature.find_chain(sc), t.rig, t.rig.armature.find_chain(tc));
  std::vector<std::pair<std::string, std::string>> out;
  for (size_t i = 0; i < jp.target_nodes.size(); ++i)
    for (int j : jp.target_nodes[i])
      out.emplace_back(t.character.skeleton.names[j],
                       jp.driven[i] ? s.character.skeleton.names[jp.source_nodes[jp.source_node[i]].back()] : "-");
  return out;
}

using Pairs = std::vector<std::pair<std::string, std::string>>;

TEST(JointIndexing, RealTopologies) {
  const auto cmu = load("cmu_01_01.bvh");
  const auto kaykit = load("kaykit_mannequin/manny_med_mod.gltf");
  const auto rigify = load("rigify_human.glb");
  const auto robot = load("RobotExpressive.glb");
  // An arm with a clavicle onto one without; KayKit's extra wrist -> hand joint follows the hand.
  EXPECT_EQ(pairing_names(*cmu, "LeftShoulder", *kaykit, "upperarm.l"),
            (Pairs{{"upperarm.l", "LeftArm"}, {"lowerarm.l", "LeftForeArm"}, {"wrist.l", "LeftHand"}, {"hand.l", "LeftHand"}}));
  // The other way: the clavicle has nothing to imitate ("-": it keeps its rest pose), the arm starts at the shoulder.
  const auto kaykit_clips = load("KayKit_Rig_Medium_MovementBasic.glb");
  EXPECT_EQ(pairing_names(*kaykit_clips, "upperarm.l", *rigify, "shoulder.L"),
            (Pairs{{"shoulder.L", "-"}, {"upper_arm.L", "upperarm.l"}, {"forearm.L", "lowerarm.l"}, {"hand.L", "wrist.l"}}));
  // A leg that ends at the toe onto one that ends at the ankle (rigify's foot branches into toe and heel).
  EXPECT_EQ(pairing_names(*cmu, "LHipJoint", *rigify, "thigh.L"),
            (Pairs{{"thigh.L", "LeftUpLeg"}, {"shin.L", "LeftLeg"}, {"foot.L", "LeftFoot"}}));
  // An arm without a wrist (the robot's palms are separate chains).
  EXPECT_EQ(pairing_names(*cmu, "LeftShoulder", *robot, "Shoulder.L"),
            (Pairs{{"Shoulder.L", "LeftShoulder"}, {"UpperArm.L", "LeftArm"}, {"LowerArm.L", "LeftForeArm"}}));
  // The robot's leg ends at the knee; its IK foot is the virtual last joint and takes the ankle.
  EXPECT_EQ(pairing_names(*cmu, "LHipJoint", *robot, "UpperLeg.L"),
            (Pairs{{"UpperLeg.L", "LeftUpLeg"}, {"LowerLeg.L", "LeftLeg"}, {"Foot.L", "LeftFoot"}}));
  // Coincident source joints: CMU's hip joint sits on the hips, so the thigh takes LeftUpLeg, and a
  // leg onto a leg pairs ankle with ankle.
  EXPECT_EQ(pairing_names(*cmu, "LHipJoint", *kaykit, "upperleg.l"),
            (Pairs{{"upperleg.l", "LeftUpLeg"}, {"lowerleg.l", "LeftLeg"}, {"foot.l", "LeftFoot"}, {"toes.l", "LeftToeBase"}}));
}

// ---- The real pairs, with numbers ----

std::vector<SegmentLabel> labels_for(const std::string& file) {
  std::ifstream in(data_path("limb_segments.json"));
  const nlohmann::json all = nlohmann::json::parse(in);
  std::vector<SegmentLabel> out;
  for (const auto& [name, pair] : all.at(file).items()) out.push_back({name, pair[0], pair[1]});
  return out;
}

struct RealPair {
  std::string source, clip, reference, target;
  std::string source_left_hand, target_left_hand, source_right_hand;
  std::vector<std::string> target_feet, source_feet;
};

class RealPairs : public ::testing::TestWithParam<RealPair> {};

TEST_P(RealPairs, BoneLengthsHandsFeetFloorAndLimbDirections) {
  const RealPair& p = GetParam();
  const auto src = load(p.source, p.reference);
  const auto dst = load(p.target);
  const Skeleton& ss = src->character.skeleton;
  const Skeleton& ts = dst->character.skeleton;
  const ChainMapping m = match_chains(src->rig, dst->rig);
  const Clip& clip = src->character.clips[src->character.find_clip(p.clip)];
  const DenseClip frames = sample_dense(ss, clip);
  const auto sw = world_transforms(ss, frames);
  const float ht = rest_height(ts), hs = rest_height(ss);
  const int ns = ss.joint_count(), nt = ts.joint_count();
  // IK off; IK auto with the default (contact) anchor, which without contacts keeps the imitated
  // pose; IK auto with the method's relative anchor, whose legs must reach their scaled goals.
  std::vector<glm::mat4> imitated;
  for (int run = 0; run < 3; ++run) {
    const IkMode mode = run == 0 ? IkMode::kOff : IkMode::kAuto;
    RetargetSettings st;
    st.defaults.ik = mode;
    if (run == 2) st.defaults.anchor = Anchor::kRelative;
    const RetargetPlan plan = compile_plan(src->rig, dst->rig, m, st, &clip).take();
    const DenseClip out = testing::retarget_with(plan, st, frames);
    const auto tw = world_transforms(ts, out);
    const char* label = run == 0 ? "IK off" : run == 1 ? "IK auto" : "IK auto, relative anchor";
    if (run == 0) imitated = tw;
    if (run == 1) {
      // Without contacts, contact-anchored legs keep the imitated pose.
      float moved = 0.0f;
      for (size_t k = 0; k < tw.size(); ++k) moved = std::max(moved, glm::length(glm::vec3(tw[k][3]) - glm::vec3(imitated[k][3])));
      EXPECT_LE(moved, 1e-5f * ht) << label;
    }
    // Bone lengths of the target unchanged.
    float bone_error = 0.0f;
    for (int f = 0; f < out.frames; f += 7)
      for (int j = 1; j < nt; ++j) {
        const int q = ts.parents[j];
        const float rest = glm::length(glm::vec3(ts.bind_world[j][3]) - glm::vec3(ts.bind_world[q][3]));
        // The pelvis's own translation is the root motion; every other bone keeps its length.
        const float now = glm::length(glm::vec3(tw[f * nt + j][3]) - glm::vec3(tw[f * nt + q][3]));
        if (j != plan.target_pelvis && dst->rig.armature.control_attach[j] < 0 && !dst->rig.armature.control_bone[j]) bone_error = std::max(bone_error, std::abs(now - rest));
      }
    EXPECT_LE(bone_error, 1e-5f * ht) << label;
    // The target's left hand follows the source's left hand: relative to the pelvis, in canonical
    // units, it stays nearer the source's left hand than the right one on (nearly) every frame.
    const int sl = ss.find(p.source_left_hand), sr = ss.find(p.source_right_hand), tl = ts.find(p.target_left_hand);
    ASSERT_TRUE(sl >= 0 && sr >= 0 && tl >= 0);
    int left_wins = 0;
    for (int f = 0; f < out.frames; ++f) {
      const glm::vec3 tp = glm::vec3(tw[f * nt + plan.target_pelvis][3]), sp = glm::vec3(sw[f * ns + plan.source_pelvis][3]);
      const glm::vec3 t = dst->rig.frame.direction(glm::vec3(tw[f * nt + tl][3]) - tp) / ht;
      const glm::vec3 a = src->rig.frame.direction(glm::vec3(sw[f * ns + sl][3]) - sp) / hs;
      const glm::vec3 b = src->rig.frame.direction(glm::vec3(sw[f * ns + sr][3]) - sp) / hs;
      left_wins += glm::length(t - a) < glm::length(t - b);
    }
    EXPECT_GE(left_wins, out.frames * 95 / 100) << label;
    // The target stands on its floor on the frames where the source's feet are on its floor, each
    // ankle measured from its own rest height above its character's lowest rest joint (a chibi
    // ankle at 12 % of height stands as a human one at 5 % does).
    auto rest_height = [](const Skeleton& k, const glm::vec3& up, int j) {
      float lowest = 1e30f;
      for (int i = 0; i < k.joint_count(); ++i) lowest = std::min(lowest, glm::dot(glm::vec3(k.bind_world[i][3]), up));
      return glm::dot(glm::vec3(k.bind_world[j][3]), up) - lowest;
    };
    int contact = 0, grounded = 0;
    float worst_float = 0.0f;
    for (int f = 0; f < out.frames; ++f) {
      float s_low = 1e30f, t_low = 1e30f;
      for (const auto& n : p.source_feet)
        s_low = std::min(s_low, glm::dot(glm::vec3(sw[f * ns + ss.find(n)][3]), plan.source_up) - rest_height(ss, plan.source_up, ss.find(n)));
      for (const auto& n : p.target_feet)
        t_low = std::min(t_low, glm::dot(glm::vec3(tw[f * nt + ts.find(n)][3]), plan.target_up) - rest_height(ts, plan.target_up, ts.find(n)));
      if (s_low - plan.source_floor > 0.03f * hs) continue;
      ++contact;
      const float gap = std::abs(t_low - plan.target_floor);
      worst_float = std::max(worst_float, gap);
      grounded += gap <= 0.03f * ht;
    }
    ASSERT_GT(contact, 0);
    // Hands and feet go where the scaled source's go: each IK chain's end against its goal (docs/method.md
    // §5, d = 1, relative anchor), as a fraction of the chain length; 95th percentile over frames.
    std::vector<float> reach;
    for (const auto& chain : plan.ik_chains) {
      const int* nodes = plan.ik_joints.data() + chain.first;
      const int end = nodes[chain.count - 1];
      float length = 0.0f;
      for (int q = 0; q + 1 < chain.count; ++q)
        length += glm::length(glm::vec3(ts.bind_world[nodes[q + 1]][3]) - glm::vec3(ts.bind_world[nodes[q]][3]));
      for (int f = 0; f < out.frames; f += 5) {
        const glm::vec3 rt = glm::vec3(tw[f * nt + nodes[0]][3]);
        const glm::vec3 offset = glm::vec3(sw[f * ns + chain.source_end][3]) - glm::vec3(sw[f * ns + chain.source_root][3]);
        const glm::vec3 goal = rt + (plan.source_to_target * offset) * (plan.height_ratio * chain.length_ratio);
        if (chain.leg) reach.push_back(glm::length(glm::vec3(tw[f * nt + end][3]) - goal) / length);
      }
    }
    std::sort(reach.begin(), reach.end());
    const float reach95 = reach.empty() ? 0.0f : reach[reach.size() * 95 / 100];
    // Limb directions follow the source's.
    const DirectionReport r = limb_direction_errors(src->rig, sw, labels_for(p.source), dst->rig, tw, labels_for(p.target), out.frames).take();
    std::printf("%s -> %s (%s): limb directions mean %.2f / p95 %.2f deg, bones %.2g, feet vs scaled goal p95 %.3f of leg length, floor: %d of %d contact frames within 3%% (worst %.3f of height)\n",
                p.source.c_str(), p.target.c_str(), label, r.mean_deg, r.p95_deg, bone_error / ht, reach95, grounded, contact, worst_float / ht);
    if (run < 2) {
      EXPECT_LE(r.mean_deg, 2.0f);
      EXPECT_LE(r.p95_deg, 10.0f);
    }
    // Every pair and mode: the CMU pairs every contact frame within 3 % of height (worst 0.025), the
    // KayKit walk 32 of its 33 (the worst 0.043, onto CesiumMan); before the feet were measured from
    // their rest heights, 10 % of CMU's contact frames onto CesiumMan and 2 % onto the KayKit
    // mannequin (whose ankle stands at 12 %) were outside.
    EXPECT_GE(grounded, contact * 95 / 100) << label;
    EXPECT_LE(worst_float, 0.045f * ht) << label;
    if (run == 2) {
      EXPECT_LE(reach95, 0.002f) << "IK auto, relative anchor: legs reach their goals";
    }
  }
}

INSTANTIATE_TEST_SUITE_P(
    Bundled, RealPairs,
    ::testing::Values(
        RealPair{"cmu_01_01.bvh", "", "", "cesiumman/CesiumMan.gltf", "LeftHand", "Skeleton_arm_joint_L__2_", "RightHand",
                 {"leg_joint_L_3", "leg_joint_R_3"}, {"LeftFoot", "RightFoot"}},
        RealPair{"cmu_01_01.bvh", "", "", "rigify_human.glb", "LeftHand", "hand.L", "RightHand",
                 {"foot.L", "foot.R"}, {"LeftFoot", "RightFoot"}},
        RealPair{"cmu_01_01.bvh", "", "", "rigify_basic_human_tpose_cm.glb", "LeftHand", "hand.L", "RightHand",
                 {"foot.L", "foot.R"}, {"LeftFoot", "RightFoot"}},
        RealPair{"cmu_01_01.bvh", "", "", "RobotExpressive.glb", "LeftHand", "LowerArm.L", "RightHand",
                 {"Foot.L", "Foot.R"}, {"LeftFoot", "RightFoot"}},
        RealPair{"cmu_01_01.bvh", "", "", "kaykit_mannequin/manny_med_mod.gltf", "LeftHand", "hand.l", "RightHand",
                 {"foot.l", "foot.r"}, {"LeftFoot", "RightFoot"}},
        RealPair{"KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", "kaykit_mannequin/manny_med_mod.gltf",
                 "cesiumman/CesiumMan.gltf", "hand.l", "Skeleton_arm_joint_L__2_", "hand.r",
                 {"leg_joint_L_3", "leg_joint_R_3"}, {"foot.l", "foot.r"}},
        RealPair{"KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", "kaykit_mannequin/manny_med_mod.gltf",
                 "RobotExpressive.glb", "hand.l", "LowerArm.L", "hand.r", {"Foot.L", "Foot.R"}, {"foot.l", "foot.r"}}),
    [](const auto& info) {  // e.g. cmu_01_01_to_CesiumMan, KayKit_Rig_Medium_MovementBasic_Walking_A_to_RobotExpressive
      auto stem = [](const std::string& path) { return path.substr(path.find_last_of('/') + 1, path.find_last_of('.') - path.find_last_of('/') - 1); };
      const std::string clip = info.param.clip.substr(info.param.clip.find('|') + 1);
      std::string name = stem(info.param.source) + (clip.empty() ? "" : "_" + clip) + "_to_" + stem(info.param.target);
      for (char& c : name) c = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ? c : '_';
      return name;
    });

// ---- IK-style control joints ----

TEST(ControlJoints, RobotFeetKeepTheirRestOffsetFromTheLegs) {
  const auto src = load("cmu_01_01.bvh");
  const auto dst = load("RobotExpressive.glb");
  const Skeleton& ts = dst->character.skeleton;
  const int foot = ts.find("Foot.L"), knee = ts.find("LowerLeg.L");
  ASSERT_EQ(dst->rig.armature.control_attach[foot], knee);
  const float rest = glm::length(glm::vec3(ts.bind_world[foot][3]) - glm::vec3(ts.bind_world[knee][3]));
  const float height = rest_height(ts);
  const ChainMapping m = match_chains(src->rig, dst->rig);
  const RetargetSettings st;
  const Clip& clip = src->character.clips[0];
  const RetargetPlan plan = compile_plan(src->rig, dst->rig, m, st, &clip).take();
  const DenseClip out = testing::retarget_with(plan, st, sample_dense(src->character.skeleton, clip));
  const auto tw = world_transforms(ts, out);
  const int n = ts.joint_count();
  float worst = 0.0f, travel = 0.0f;
  for (int f = 0; f < out.frames; ++f) {
    const glm::mat4 want = tw[f * n + knee] * (glm::inverse(ts.bind_world[knee]) * ts.bind_world[foot]);
    worst = std::max(worst, glm::length(glm::vec3(tw[f * n + foot][3]) - glm::vec3(want[3])));
    worst = std::max(worst, std::abs(glm::length(glm::vec3(tw[f * n + foot][3]) - glm::vec3(tw[f * n + knee][3])) - rest));
    travel = std::max(travel, glm::length(glm::vec3(tw[f * n + foot][3]) - glm::vec3(tw[foot][3])));
  }
  std::printf("RobotExpressive Foot.L: rest distance to LowerLeg.L %.3f; worst deviation %.2g of height; travels %.2f of height\n",
              rest, worst / height, travel / height);
  EXPECT_NEAR(rest, 0.928f, 0.01f);
  EXPECT_LE(worst, 1e-5f * height);
  EXPECT_GT(travel, 0.3f * height);  // the feet walk with the legs
}

// ---- Real-time use: settings change between frames without a new plan ----

TEST(RealTime, SettingsChangeBetweenFramesWithoutRecompiling) {
  const auto src = load("cmu_01_01.bvh");
  const auto dst = load("rigify_human.glb");
  const ChainMapping m = match_chains(src->rig, dst->rig);
  RetargetSettings st;
  const Clip& clip = src->character.clips[0];
  RetargetPlan plan = compile_plan(src->rig, dst->rig, m, st, &clip).take();
  const DenseClip frames = sample_dense_at_rate(src->character.skeleton, clip, 2.0f);
  FrameScratch scratch;
  scratch.reserve(plan);
  std::vector<Transform> a(plan.target_joints), b(plan.target_joints);
  retarget_frame(plan, frames.frame(10), frames.ancestor_world[10], a, scratch).take();
  st.root.in_place = true;
  st.defaults.ik = IkMode::kOff;
  apply_settings(plan, st);  // no recompilation
  retarget_frame(plan, frames.frame(10), frames.ancestor_world[10], b, scratch).take();
  const int pelvis = plan.target_pelvis;
  EXPECT_GT(glm::length(a[pelvis].translation - b[pelvis].translation), 1e-3f);
  // The same as a plan compiled with those settings, bit for bit.
  const RetargetPlan fresh = compile_plan(src->rig, dst->rig, m, st, &clip).take();
  std::vector<Transform> c(plan.target_joints);
  retarget_frame(fresh, frames.frame(10), frames.ancestor_world[10], c, scratch).take();
  for (int j = 0; j < plan.target_joints; ++j) EXPECT_EQ(b[j].translation, c[j].translation);
  // Same settings again: the same pose (no state carried between frames).
  retarget_frame(plan, frames.frame(10), frames.ancestor_world[10], c, scratch).take();
  for (int j = 0; j < plan.target_joints; ++j) EXPECT_EQ(b[j].rotation, c[j].rotation);
}

}  // namespace
}  // namespace chainshift
