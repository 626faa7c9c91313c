// Chains (docs/method.md §2, §7.1) on a hand-built skeleton and on the bundled files, and the canonical
// frame (docs/method.md §1) of every bundled character.
#include "chainshift/armature.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "chainshift/canonical.h"
#include "chainshift/error.h"
#include "chainshift/matching.h"
#include "rig_transforms.h"
#include "../test_util.h"

namespace chainshift {
namespace {

using testing::ChainSpec;
using testing::JointSpec;
using testing::chain_specs;
using testing::hand_built;
using testing::load_or_fail;

// A small biped whose names sort in the opposite order to the hierarchy (Z... is the root), with a
// root bone above the pelvis, a tail and a thumb hanging directly on branching joints (one-joint
// chains), an End Site under the head and fingers on one hand only. Positions in metres, +X left.
std::vector<JointSpec> biped() {
  return {
      {"Zroot", "", {0, 0.1f, 0}},
      {"Yhips", "Zroot", {0, 0.9f, 0}},  // pelvis: spine, two legs and a tail branch here
      {"Wspine", "Yhips", {0, 0.2f, 0}},
      {"Vchest", "Wspine", {0, 0.3f, 0}},  // neck and both arms branch here
      {"Uneck", "Vchest", {0, 0.1f, 0}},
      {"Thead", "Uneck", {0, 0.1f, 0}},
      {"Thead_end", "Thead", {0, 0.15f, 0}, true, true},
      {"Sarm_L", "Vchest", {0.2f, 0, 0}},
      {"Rforearm_L", "Sarm_L", {0.3f, 0, 0}},
      {"Qhand_L", "Rforearm_L", {0.25f, 0, 0}},  // finger and thumb branch here
      {"Pfinger_L", "Qhand_L", {0.1f, 0, 0}},
      {"Ofinger2_L", "Pfinger_L", {0.05f, 0, 0}},
      {"Nthumb_L", "Qhand_L", {0.04f, 0, 0.03f}},
      {"Marm_R", "Vchest", {-0.2f, 0, 0}},
      {"Lforearm_R", "Marm_R", {-0.3f, 0, 0}},
      {"Khand_R", "Lforearm_R", {-0.25f, 0, 0}},
      {"Jleg_L", "Yhips", {0.1f, -0.1f, 0}},
      {"Iknee_L", "Jleg_L", {0, -0.45f, 0.03f}},
      {"Hankle_L", "Iknee_L", {0, -0.4f, -0.03f}},
      {"Gtoe_L", "Hankle_L", {0, -0.05f, 0.12f}},
      {"Fleg_R", "Yhips", {-0.1f, -0.1f, 0}},
      {"Eknee_R", "Fleg_R", {0, -0.45f, 0.03f}},
      {"Dankle_R", "Eknee_R", {0, -0.4f, -0.03f}},
      {"Ctoe_R", "Dankle_R", {0, -0.05f, 0.12f}},
      {"Btail", "Yhips", {0, 0, -0.1f}},
  };
}

const std::vector<ChainSpec> kBipedChains = {
    {"Zroot", {"Zroot", "Yhips"}},
    {"Wspine", {"Wspine", "Vchest"}},
    {"Uneck", {"Uneck", "Thead"}},
    {"Sarm_L", {"Sarm_L", "Rforearm_L", "Qhand_L"}},
    {"Pfinger_L", {"Pfinger_L", "Ofinger2_L"}},
    {"Nthumb_L", {"Nthumb_L"}},
    {"Marm_R", {"Marm_R", "Lforearm_R", "Khand_R"}},
    {"Jleg_L", {"Jleg_L", "Iknee_L", "Hankle_L", "Gtoe_L"}},
    {"Fleg_R", {"Fleg_R", "Eknee_R", "Dankle_R", "Ctoe_R"}},
    {"Btail", {"Btail"}},
};

float bone(const Skeleton& s, const std::string& a, const std::string& b) {
  return glm::length(glm::vec3(s.bind_world[s.find(a)][3]) - glm::vec3(s.bind_world[s.find(b)][3]));
}

// Inserts `extra` after the joint named `after` (the list stays parents first).
std::vector<JointSpec> with(std::vector<JointSpec> specs, const std::string& after, std::vector<JointSpec> extra) {
  auto it = std::find_if(specs.begin(), specs.end(), [&](const JointSpec& j) { return j.name == after; });
  EXPECT_NE(it, specs.end());
  specs.insert(it + 1, extra.begin(), extra.end());
  return specs;
}

void expect_hierarchy_order(const Skeleton& s, const Armature& a) {
  for (size_t c = 1; c < a.chains.size(); ++c) {
    EXPECT_GE(a.chains[c].parent_chain, 0) << a.chains[c].name;
    EXPECT_LT(a.chains[c].parent_chain, static_cast<int>(c)) << a.chains[c].name << ": parent chain after it";
    const int parent_joint = s.parents[a.chains[c].joints[0]];
    EXPECT_EQ(a.chain_of(parent_joint), a.chains[c].parent_chain) << a.chains[c].name;
  }
  EXPECT_EQ(a.chains[0].parent_chain, -1);
  EXPECT_EQ(a.chains[0].joints[0], 0);
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const Error& e) {
    return e.what();
  }
  return "(no error)";
}

// ---- docs/method.md §7.1 on a hand-built skeleton ----

TEST(ArmatureChains, BranchedSkeletonFollowsTheChainRules) {
  const Character ch = hand_built(biped(), false);
  const Skeleton& s = ch.skeleton;
  const Armature a = build_armature(ch).take();
  EXPECT_EQ(chain_specs(s, a), kBipedChains);
  EXPECT_EQ(a.pelvis, s.find("Yhips"));
  expect_hierarchy_order(s, a);
  // Hierarchy order is not name order: the names were chosen to sort backwards.
  std::vector<std::string> names;
  for (const Chain& c : a.chains) names.push_back(c.name);
  EXPECT_FALSE(std::is_sorted(names.begin(), names.end()));

  auto chain = [&](const std::string& n) -> const Chain& { return a.chains[a.find_chain(n)]; };
  EXPECT_EQ(chain("Wspine").parent_chain, a.find_chain("Zroot"));
  EXPECT_EQ(chain("Uneck").parent_chain, a.find_chain("Wspine"));
  EXPECT_EQ(chain("Sarm_L").parent_chain, a.find_chain("Wspine"));
  EXPECT_EQ(chain("Pfinger_L").parent_chain, a.find_chain("Sarm_L"));
  EXPECT_EQ(chain("Nthumb_L").parent_chain, a.find_chain("Sarm_L"));
  EXPECT_EQ(chain("Jleg_L").parent_chain, a.find_chain("Zroot"));
  EXPECT_EQ(chain("Btail").parent_chain, a.find_chain("Zroot"));

  // |C|: rest bones from the chain root to its end; the bone into the chain root is not counted.
  EXPECT_NEAR(chain("Zroot").length, 0.9f, 1e-6f);
  EXPECT_NEAR(chain("Wspine").length, 0.3f, 1e-6f);
  EXPECT_NEAR(chain("Uneck").length, 0.1f, 1e-6f);  // the End Site is not a chain joint
  EXPECT_NEAR(chain("Sarm_L").length, 0.55f, 1e-6f);
  EXPECT_NEAR(chain("Pfinger_L").length, 0.05f, 1e-6f);
  EXPECT_EQ(chain("Nthumb_L").length, 0.0f);
  EXPECT_EQ(chain("Btail").length, 0.0f);
  EXPECT_NEAR(chain("Jleg_L").length,
              bone(s, "Jleg_L", "Iknee_L") + bone(s, "Iknee_L", "Hankle_L") + bone(s, "Hankle_L", "Gtoe_L"), 1e-6f);

  // End Sites are never chain joints.
  EXPECT_EQ(a.chain_of(s.find("Thead_end")), -1);
  for (const Chain& c : a.chains) EXPECT_EQ(c.virtual_end, -1) << c.name;
  for (int j = 0; j < s.joint_count(); ++j) {
    EXPECT_EQ(a.control_bone[j], 0) << s.names[j];
    EXPECT_EQ(a.control_attach[j], -1) << s.names[j];
    if (!s.end_site[j]) {
      EXPECT_GE(a.chain_of(j), 0) << s.names[j] << " is in no chain";
    }
  }
}

TEST(ArmatureChains, RootChainEndsAtALeafWhenNothingBranches) {
  const Character ch = hand_built({{"a", "", {0, 1, 0}}, {"b", "a", {0, 1, 0}}, {"c", "b", {0, 1, 0}}}, false);
  const Armature a = build_armature(ch).take();
  EXPECT_EQ(chain_specs(ch.skeleton, a), (std::vector<ChainSpec>{{"a", {"a", "b", "c"}}}));
  EXPECT_EQ(a.pelvis, 2);
  EXPECT_NEAR(a.chains[0].length, 2.0f, 1e-6f);
}

// The biped with control bones: a pole-target leaf on the knee (would split the leg), a
// non-deforming IK sub-tree on the root bone (would end the root chain at the root) and a
// non-deforming chest between deforming joints (kept).
std::vector<JointSpec> biped_with_controls() {
  std::vector<JointSpec> specs = biped();
  for (JointSpec& j : specs)
    if (j.name == "Vchest" || j.name == "Zroot") j.deforms = false;
  specs = with(specs, "Iknee_L", {{"Apole_L", "Iknee_L", {0, 0, 0.5f}, false}});
  specs = with(specs, "Zroot", {{"Xik", "Zroot", {0.3f, 0, 0.2f}, false}, {"Xik_tip", "Xik", {0, 0.1f, 0}, false}});
  return specs;
}

TEST(ArmatureChains, ControlBonesAreSkippedWithoutSplittingChains) {
  const Character ch = hand_built(biped_with_controls(), true);
  const Skeleton& s = ch.skeleton;
  const Armature a = build_armature(ch).take();
  EXPECT_EQ(chain_specs(s, a), kBipedChains);
  EXPECT_EQ(a.pelvis, s.find("Yhips"));
  expect_hierarchy_order(s, a);
  for (const char* name : {"Apole_L", "Xik", "Xik_tip"}) {
    EXPECT_EQ(a.control_bone[s.find(name)], 1) << name;
    EXPECT_EQ(a.chain_of(s.find(name)), -1) << name;
  }
  // Non-deforming, but with deforming descendants: kept.
  for (const char* name : {"Zroot", "Vchest"}) EXPECT_EQ(a.control_bone[s.find(name)], 0) << name;
}

TEST(ArmatureChains, WithoutMeshesNothingIsAControlBone) {
  const Character ch = hand_built(biped_with_controls(), false);
  const Skeleton& s = ch.skeleton;
  const Armature a = build_armature(ch).take();
  for (int j = 0; j < s.joint_count(); ++j) EXPECT_EQ(a.control_bone[j], 0) << s.names[j];
  // The IK sub-tree now branches the root, and the pole target splits the leg at the knee.
  EXPECT_EQ(a.chains[0].joints, std::vector<int>{0});
  EXPECT_EQ(a.pelvis, 0);
  const std::vector<ChainSpec> specs = chain_specs(s, a);
  EXPECT_NE(std::find(specs.begin(), specs.end(), ChainSpec{"Jleg_L", {"Jleg_L", "Iknee_L"}}), specs.end());
  EXPECT_NE(std::find(specs.begin(), specs.end(), ChainSpec{"Hankle_L", {"Hankle_L", "Gtoe_L"}}), specs.end());
  EXPECT_NE(std::find(specs.begin(), specs.end(), ChainSpec{"Apole_L", {"Apole_L"}}), specs.end());
  EXPECT_NE(std::find(specs.begin(), specs.end(), ChainSpec{"Xik", {"Xik", "Xik_tip"}}), specs.end());
  expect_hierarchy_order(s, a);

  // skip_control_bones = false keeps them even with meshes.
  const Character meshed = hand_built(biped_with_controls(), true);
  ArmatureOptions keep;
  keep.skip_control_bones = false;
  EXPECT_EQ(chain_specs(meshed.skeleton, build_armature(meshed, keep).take()), specs);
}

TEST(ArmatureChains, JointsMissingFromTheReferenceAreControlBones) {
  const Character ch = hand_built(biped_with_controls(), false);  // an animation file: no meshes
  const Character reference = hand_built(biped(), true);
  ArmatureOptions options;
  options.reference = &reference.skeleton;
  const Armature a = build_armature(ch, options).take();
  EXPECT_EQ(chain_specs(ch.skeleton, a), kBipedChains);
  for (const char* name : {"Apole_L", "Xik", "Xik_tip"}) EXPECT_EQ(a.control_bone[ch.skeleton.find(name)], 1) << name;
  EXPECT_EQ(a.control_bone[ch.skeleton.find("Vchest")], 0);
}

// ---- Armature edits ----

TEST(ArmatureEdits, HandChainsReplaceTheAutomaticOnes) {
  const Character ch = hand_built(biped(), false);
  const Skeleton& s = ch.skeleton;
  ArmatureOptions options;
  // Listed out of hierarchy order on purpose.
  options.edits.chains = {{"left arm", "Sarm_L", "Ofinger2_L"}, {"head", "Uneck", "Thead"}, {"body", "Zroot", "Vchest"}};
  const Armature a = build_armature(ch, options).take();
  EXPECT_EQ(chain_specs(s, a), (std::vector<ChainSpec>{{"body", {"Zroot", "Yhips", "Wspine", "Vchest"}},
                                                        {"head", {"Uneck", "Thead"}},
                                                        {"left arm", {"Sarm_L", "Rforearm_L", "Qhand_L", "Pfinger_L", "Ofinger2_L"}}}));
  EXPECT_EQ(a.pelvis, s.find("Vchest"));
  EXPECT_EQ(a.chains[1].parent_chain, 0);
  EXPECT_EQ(a.chains[2].parent_chain, 0);
  EXPECT_NEAR(a.chains[0].length, 1.4f, 1e-6f);
  EXPECT_NEAR(a.chains[2].length, 0.7f, 1e-6f);
  // A one-joint hand chain (root == end), unnamed: named after its joint.
  options.edits.chains = {{"", "Zroot", "Zroot"}, {"", "Btail", "Btail"}};
  EXPECT_EQ(chain_specs(s, build_armature(ch, options).take()), (std::vector<ChainSpec>{{"Zroot", {"Zroot"}}, {"Btail", {"Btail"}}}));
}

TEST(ArmatureEdits, RenameControlsAndAttach) {
  // A leaf control joint on the root (an IK foot) attached to the left toe.
  std::vector<JointSpec> specs = with(biped(), "Zroot", {{"IKfoot_L", "Zroot", {0.1f, 0, 0.3f}}});
  const Character ch = hand_built(specs, false);
  const Skeleton& s = ch.skeleton;
  ArmatureOptions options;
  options.edits.rename = {{"Sarm_L", "arm.L"}, {"Zroot", "root"}};
  options.edits.controls = {"Btail", "Nthumb_L"};
  options.edits.attach = {{"IKfoot_L", "Gtoe_L"}};
  const Armature a = build_armature(ch, options).take();
  std::vector<ChainSpec> expected = kBipedChains;
  expected[0].name = "root";
  expected[3].name = "arm.L";
  // With the thumb a control bone the hand no longer branches: the arm runs on into the finger.
  expected[3].joints.insert(expected[3].joints.end(), {"Pfinger_L", "Ofinger2_L"});
  expected.erase(expected.begin() + 9);  // Btail
  expected.erase(expected.begin() + 4, expected.begin() + 6);  // Pfinger_L, Nthumb_L
  ASSERT_EQ(expected[5].name, "Jleg_L");
  expected[5].joints.push_back("IKfoot_L");  // with its virtual end
  EXPECT_EQ(chain_specs(s, a), expected);
  EXPECT_EQ(a.control_bone[s.find("Btail")], 1);
  EXPECT_EQ(a.control_bone[s.find("Nthumb_L")], 1);
  EXPECT_EQ(a.chain_of(s.find("Btail")), -1);

  const int leg = a.find_chain("Jleg_L");
  ASSERT_GE(leg, 0);
  EXPECT_EQ(a.chains[leg].virtual_end, s.find("IKfoot_L"));
  EXPECT_EQ(a.chains[leg].end(), s.find("IKfoot_L"));
  EXPECT_EQ(a.chain_of(s.find("IKfoot_L")), leg);
  EXPECT_EQ(a.control_attach[s.find("IKfoot_L")], s.find("Gtoe_L"));
  EXPECT_NEAR(a.chains[leg].length,
              bone(s, "Jleg_L", "Iknee_L") + bone(s, "Iknee_L", "Hankle_L") + bone(s, "Hankle_L", "Gtoe_L") + bone(s, "Gtoe_L", "IKfoot_L"),
              1e-6f);
  // The attached joint no longer branches the root: the root chain still reaches the pelvis.
  EXPECT_EQ(a.pelvis, s.find("Yhips"));
}

TEST(ArmatureEdits, UnknownNamesAreErrorsNamingThem) {
  const Character ch = hand_built(biped(), false);
  // The message names the file and the offending name.
  auto expect_error = [&](const ArmatureEdits& e, const std::string& needle) {
    ArmatureOptions o;
    o.edits = e;
    const std::string msg = error_of([&] { build_armature(ch, o).take(); });
    EXPECT_EQ(msg.rfind("handmade.glb", 0), 0u) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  };
  ArmatureEdits e;
  e.controls = {"NoSuchControl"};
  expect_error(e, "'NoSuchControl'");
  e = {};
  e.attach = {{"NoSuchFoot", "Gtoe_L"}};
  expect_error(e, "'NoSuchFoot'");
  e = {};
  e.attach = {{"Btail", "NoSuchLimb"}};
  expect_error(e, "'NoSuchLimb'");
  e = {};
  e.chains = {{"arm", "NoSuchRoot", "Qhand_L"}};
  expect_error(e, "'NoSuchRoot'");
  e = {};
  e.chains = {{"arm", "Sarm_L", "NoSuchEnd"}};
  expect_error(e, "'NoSuchEnd'");
  e = {};
  e.rename = {{"NoSuchChain", "x"}};
  expect_error(e, "'NoSuchChain'");
  // A hand chain whose root is not an ancestor of its end, and two chains sharing a joint.
  e = {};
  e.chains = {{"bad", "Sarm_L", "Marm_R"}};
  expect_error(e, "not an ancestor");
  e = {};
  e.chains = {{"body", "Zroot", "Vchest"}, {"spine", "Wspine", "Thead"}};
  expect_error(e, "'Wspine'");
}

// ---- IK-style control joints detected from the clips (docs/method.md §2) ----

// A robot-like rig: legs that end at the knee and IK feet hanging from the root bone, which the clip
// moves by translation so that they follow the shins (the foot 0.45 below the knee). `stretch`
// frames of every ten pull the feet off by 3 % of height (the 80th-percentile statistic must
// ignore them); `wobble` adds a drift that is not rigid at all; `offset` holds the feet that much
// (in heights) below where the shins end on every frame.
Character ik_feet_rig(int stretch, float wobble, float offset = 0.0f) {
  Character ch = hand_built({{"Zroot", "", {0, 0, 0}},
                             {"IKfoot_L", "Zroot", {0.1f, 0.05f, 0}},
                             {"Yhips", "Zroot", {0, 1, 0}},
                             {"Wspine", "Yhips", {0, 0.3f, 0}},
                             {"Uneck", "Wspine", {0, 0.4f, 0}},
                             {"Jleg_L", "Yhips", {0.1f, -0.05f, 0}},
                             {"Iknee_L", "Jleg_L", {0, -0.45f, 0}},
                             {"Fleg_R", "Yhips", {-0.1f, -0.05f, 0}},
                             {"Eknee_R", "Fleg_R", {0, -0.45f, 0}},
                             {"IKfoot_R", "Zroot", {-0.1f, 0.05f, 0}}},
                            true);
  const Skeleton& s = ch.skeleton;
  const float height = rest_height(s);
  Clip clip;
  clip.name = "Walk";
  const int frames = 40;
  for (int f = 0; f < frames; ++f) clip.frame_times.push_back(static_cast<float>(f) / 24.0f);
  clip.duration = clip.frame_times.back();
  for (const std::string side : {"L", "R"}) {
    const float sign = side == "L" ? 1.0f : -1.0f;
    Channel hip{s.find(side == "L" ? "Jleg_L" : "Fleg_R"), ChannelPath::kRotation, Interpolation::kLinear, clip.frame_times, {}};
    Channel knee{s.find(side == "L" ? "Iknee_L" : "Eknee_R"), ChannelPath::kRotation, Interpolation::kLinear, clip.frame_times, {}};
    Channel foot{s.find("IKfoot_" + side), ChannelPath::kTranslation, Interpolation::kLinear, clip.frame_times, {}};
    for (int f = 0; f < frames; ++f) {
      const float phase = static_cast<float>(f) * 0.3f + (side == "L" ? 0.0f : 3.14159f);
      const glm::quat qh = glm::angleAxis(0.6f * std::sin(phase), glm::vec3(1, 0, 0));
      const glm::quat qk = glm::angleAxis(0.5f * (1.0f - std::cos(phase)), glm::vec3(1, 0, 0));  // the knee bends
      hip.values.insert(hip.values.end(), {qh.x, qh.y, qh.z, qh.w});
      knee.values.insert(knee.values.end(), {qk.x, qk.y, qk.z, qk.w});
      const glm::vec3 hip_world(sign * 0.1f, 0.95f, 0.0f);
      glm::vec3 p = hip_world + qh * (glm::vec3(0, -0.45f, 0) + qk * glm::vec3(0, -0.45f, 0));
      if (f % 10 < stretch) p.y += 0.03f * height;
      p.y -= offset * height;
      p.z += wobble * height * std::sin(static_cast<float>(f) * 1.7f);
      foot.values.insert(foot.values.end(), {p.x, p.y, p.z});
    }
    clip.channels.push_back(std::move(hip));
    clip.channels.push_back(std::move(knee));
    clip.channels.push_back(std::move(foot));
  }
  ch.clips.push_back(std::move(clip));
  return ch;
}

TEST(ArmatureControlJoints, IkFeetThatFollowTheShinsAreVirtualEnds) {
  for (int stretch : {0, 1}) {
    SCOPED_TRACE(stretch);
    const Character ch = ik_feet_rig(stretch, 0.0f);
    const Skeleton& s = ch.skeleton;
    const Armature a = build_armature(ch).take();
    EXPECT_EQ(chain_specs(s, a), (std::vector<ChainSpec>{{"Zroot", {"Zroot", "Yhips"}},
                                                         {"Wspine", {"Wspine", "Uneck"}},
                                                         {"Jleg_L", {"Jleg_L", "Iknee_L", "IKfoot_L"}},
                                                         {"Fleg_R", {"Fleg_R", "Eknee_R", "IKfoot_R"}}}));
    EXPECT_EQ(a.pelvis, s.find("Yhips"));
    // The knee bends, so only the knee keeps a constant distance.
    EXPECT_EQ(a.control_attach[s.find("IKfoot_L")], s.find("Iknee_L"));
    EXPECT_EQ(a.control_attach[s.find("IKfoot_R")], s.find("Eknee_R"));
    const Chain& leg = a.chains[a.find_chain("Jleg_L")];
    EXPECT_EQ(leg.virtual_end, s.find("IKfoot_L"));
    EXPECT_NEAR(leg.length, 0.9f, 1e-5f);
  }
}

TEST(ArmatureControlJoints, FeetPulledOffOnSomeFramesStillFollowTheirLimbEnd) {
  // Pulled off on 3 frames of every 10 (more than the 80th-percentile statistic forgives), or
  // wobbling: the foot still sits at its rest distance from the knee, the limb end nearest to it, on
  // most frames, as authored IK stretch leaves it (the Quaternius dinosaurs' feet, 12-42 % of height).
  for (const Character& ch : {ik_feet_rig(3, 0.0f), ik_feet_rig(0, 0.05f)}) {
    const Armature a = build_armature(ch).take();
    EXPECT_EQ(a.control_attach[ch.skeleton.find("IKfoot_L")], ch.skeleton.find("Iknee_L"));
    EXPECT_EQ(a.control_attach[ch.skeleton.find("IKfoot_R")], ch.skeleton.find("Eknee_R"));
  }
}

TEST(ArmatureControlJoints, FeetThatLeaveTheirRestDistanceOrNeverMoveAreNotControlJoints) {
  // Held 10 % of height away from the rest distance on every frame: not attached to the knee.
  for (const Character& ch : {ik_feet_rig(0, 0.0f, 0.1f), ik_feet_rig(0, 0.0f, -0.1f)}) {
    const Armature a = build_armature(ch).take();
    EXPECT_EQ(a.control_attach[ch.skeleton.find("IKfoot_L")], -1);
    EXPECT_EQ(a.chains[0].joints, std::vector<int>{0});  // the feet branch the root
    EXPECT_GE(a.find_chain("IKfoot_L"), 0);
  }
  // Not moved by translation (a rigid part on the root): not a candidate, whatever its distances.
  Character still = ik_feet_rig(0, 0.0f);
  still.clips[0].channels.erase(std::remove_if(still.clips[0].channels.begin(), still.clips[0].channels.end(),
                                               [](const Channel& c) { return c.path == ChannelPath::kTranslation; }),
                                still.clips[0].channels.end());
  EXPECT_EQ(build_armature(still).take().control_attach[still.skeleton.find("IKfoot_L")], -1);
  // No clips: nothing to detect from.
  Character no_clips = ik_feet_rig(0, 0.0f);
  no_clips.clips.clear();
  EXPECT_EQ(build_armature(no_clips).take().control_attach[no_clips.skeleton.find("IKfoot_L")], -1);
}

// ---- The real files' chains, written out (checked by eye against docs/method.md §2 and the data README) ----

std::vector<ChainSpec> chains_of(const std::string& file, const ArmatureOptions& options = {}) {
  const Character ch = load_or_fail(file);
  return chain_specs(ch.skeleton, build_armature(ch, options).take());
}

TEST(ArmatureRealFiles, CmuChains) {
  // Hips branches three ways (coincident LHipJoint, RHipJoint, LowerBack): a one-joint root chain.
  // Spine1 branches into the neck and the clavicles, the hands into fingers and thumbs; End Sites
  // never appear; LThumb's only child is an End Site, so it is a one-joint chain.
  EXPECT_EQ(chains_of("cmu_01_01.bvh"),
            (std::vector<ChainSpec>{
                {"Hips", {"Hips"}},
                {"LHipJoint", {"LHipJoint", "LeftUpLeg", "LeftLeg", "LeftFoot", "LeftToeBase"}},
                {"RHipJoint", {"RHipJoint", "RightUpLeg", "RightLeg", "RightFoot", "RightToeBase"}},
                {"LowerBack", {"LowerBack", "Spine", "Spine1"}},
                {"Neck", {"Neck", "Neck1", "Head"}},
                {"LeftShoulder", {"LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"}},
                {"LeftFingerBase", {"LeftFingerBase", "LFingers"}},
                {"LThumb", {"LThumb"}},
                {"RightShoulder", {"RightShoulder", "RightArm", "RightForeArm", "RightHand"}},
                {"RightFingerBase", {"RightFingerBase", "RFingers"}},
                {"RThumb", {"RThumb"}},
            }));
}

TEST(ArmatureRealFiles, CesiumManChains) {
  // The root joint branches into the spine and both legs; the arms are numbered in opposite
  // directions left and right.
  const std::vector<ChainSpec> expected = {
      {"Skeleton_torso_joint_1", {"Skeleton_torso_joint_1"}},
      {"Skeleton_torso_joint_2", {"Skeleton_torso_joint_2", "torso_joint_3"}},
      {"Skeleton_neck_joint_1", {"Skeleton_neck_joint_1", "Skeleton_neck_joint_2"}},
      {"Skeleton_arm_joint_L__4_", {"Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_L__3_", "Skeleton_arm_joint_L__2_"}},
      {"Skeleton_arm_joint_R", {"Skeleton_arm_joint_R", "Skeleton_arm_joint_R__2_", "Skeleton_arm_joint_R__3_"}},
      {"leg_joint_L_1", {"leg_joint_L_1", "leg_joint_L_2", "leg_joint_L_3", "leg_joint_L_5"}},
      {"leg_joint_R_1", {"leg_joint_R_1", "leg_joint_R_2", "leg_joint_R_3", "leg_joint_R_5"}},
  };
  EXPECT_EQ(chains_of("cesiumman/CesiumMan.gltf"), expected);
  EXPECT_EQ(chains_of("cesiumman_walk.bvh"), expected);  // its BVH copy: same topology, no End Sites
}

TEST(ArmatureRealFiles, RigifyHumanChains) {
  // The heel splits the leg at the ankle (toe and heel are one-joint chains); palm.01 carries the
  // index finger and the thumb, so it is a one-joint chain; breast and pelvis side bones deform
  // and are one-joint chains on the root.
  std::vector<ChainSpec> expected = {
      {"spine", {"spine"}},
      {"spine.001", {"spine.001", "spine.002", "spine.003"}},
      {"spine.004", {"spine.004", "spine.005", "spine.006"}},
  };
  for (const std::string side : {"L", "R"}) {
    auto n = [&](const std::string& base) { return base + "." + side; };
    expected.push_back({n("shoulder"), {n("shoulder"), n("upper_arm"), n("forearm"), n("hand")}});
    expected.push_back({n("palm.01"), {n("palm.01")}});
    expected.push_back({n("f_index.01"), {n("f_index.01"), n("f_index.02"), n("f_index.03")}});
    expected.push_back({n("thumb.01"), {n("thumb.01"), n("thumb.02"), n("thumb.03")}});
    expected.push_back({n("palm.02"), {n("palm.02"), n("f_middle.01"), n("f_middle.02"), n("f_middle.03")}});
    expected.push_back({n("palm.03"), {n("palm.03"), n("f_ring.01"), n("f_ring.02"), n("f_ring.03")}});
    expected.push_back({n("palm.04"), {n("palm.04"), n("f_pinky.01"), n("f_pinky.02"), n("f_pinky.03")}});
  }
  expected.push_back({"breast.L", {"breast.L"}});
  expected.push_back({"breast.R", {"breast.R"}});
  expected.push_back({"pelvis.L", {"pelvis.L"}});
  expected.push_back({"pelvis.R", {"pelvis.R"}});
  for (const std::string side : {"L", "R"}) {
    expected.push_back({"thigh." + side, {"thigh." + side, "shin." + side, "foot." + side}});
    expected.push_back({"toe." + side, {"toe." + side}});
    expected.push_back({"heel.02." + side, {"heel.02." + side}});
  }
  EXPECT_EQ(chains_of("rigify_human.glb"), expected);
}

TEST(ArmatureRealFiles, RobotExpressiveRootChainControlBonesAndIkFeet) {
  const Character ch = load_or_fail("RobotExpressive.glb");
  const Skeleton& s = ch.skeleton;
  const Armature a = build_armature(ch).take();
  // The root bone carries only controls and the body: the root chain runs on to Body.
  EXPECT_EQ(chain_specs(s, a).front(), (ChainSpec{"Bone", {"Bone", "Body"}}));
  EXPECT_EQ(s.names[a.pelvis], "Body");
  for (const char* pole : {"PoleTarget.L", "PoleTarget.R"}) {
    EXPECT_EQ(a.control_bone[s.find(pole)], 1) << pole;
    EXPECT_EQ(a.chain_of(s.find(pole)), -1) << pole;
  }
  // Hips, Abdomen and Neck deform nothing themselves but lie between deforming joints: kept.
  for (const char* kept : {"Bone", "Hips", "Abdomen", "Torso", "Neck"}) EXPECT_EQ(a.control_bone[s.find(kept)], 0) << kept;
  // The IK feet keep a constant distance to the knees over the clips: the legs' virtual ends.
  for (const std::string side : {"L", "R"}) {
    const int leg = a.find_chain("UpperLeg." + side);
    ASSERT_GE(leg, 0);
    EXPECT_EQ(a.chains[leg].joints, (std::vector<int>{s.find("UpperLeg." + side), s.find("LowerLeg." + side)}));
    EXPECT_EQ(a.chains[leg].virtual_end, s.find("Foot." + side));
    EXPECT_EQ(a.control_attach[s.find("Foot." + side)], s.find("LowerLeg." + side));
    EXPECT_NEAR(a.chains[leg].length, bone(s, "UpperLeg." + side, "LowerLeg." + side) + bone(s, "LowerLeg." + side, "Foot." + side),
                1e-5f * a.chains[leg].length);
  }
  EXPECT_EQ(chain_specs(s, a),
            (std::vector<ChainSpec>{
                {"Bone", {"Bone", "Body"}},
                {"Hips", {"Hips", "Abdomen", "Torso"}},
                {"Neck", {"Neck", "Head"}},
                {"Shoulder.L", {"Shoulder.L", "UpperArm.L", "LowerArm.L"}},
                {"Palm2.L", {"Palm2.L", "Middle1.L", "Middle2.L"}},
                {"Thumb.L", {"Thumb.L", "Thumb2.L"}},
                {"Palm1.L", {"Palm1.L", "Index.L", "Index2.L"}},
                {"Palm3.L", {"Palm3.L", "Ring1.L", "Ring2.L"}},
                {"Shoulder.R", {"Shoulder.R", "UpperArm.R", "LowerArm.R"}},
                {"Palm2.R", {"Palm2.R", "Middle1.R", "Middle2.R"}},
                {"Thumb.R", {"Thumb.R", "Thumb2.R"}},
                {"Palm1.R", {"Palm1.R", "Index.R", "Index2.R"}},
                {"Palm3.R", {"Palm3.R", "Ring1.R", "Ring2.R"}},
                {"UpperLeg.L", {"UpperLeg.L", "LowerLeg.L", "Foot.L"}},
                {"UpperLeg.R", {"UpperLeg.R", "LowerLeg.R", "Foot.R"}},
            }));
  // Without the clips nothing says the feet are IK controls: they are one-joint chains on the root,
  // which then branches, and the root chain is the root bone alone.
  ArmatureOptions no_detect;
  no_detect.detect_control_joints = false;
  const Armature b = build_armature(ch, no_detect).take();
  EXPECT_EQ(b.chains[0].joints, std::vector<int>{0});
  EXPECT_GE(b.find_chain("Foot.L"), 0);
}

TEST(ArmatureRealFiles, KayKitHandSlotsAreControlBonesOnlyWithTheMannequinAsReference) {
  const Character anim = load_or_fail("KayKit_Rig_Medium_MovementBasic.glb");
  const Character mannequin = load_or_fail("kaykit_mannequin/manny_med_mod.gltf");
  const Skeleton& s = anim.skeleton;
  ArmatureOptions with_reference;
  with_reference.reference = &mannequin.skeleton;
  const Armature a = build_armature(anim, with_reference).take();
  std::vector<ChainSpec> expected = {
      {"root", {"root", "hips"}},
      {"spine", {"spine", "chest"}},
      {"upperarm.l", {"upperarm.l", "lowerarm.l", "wrist.l", "hand.l"}},
      {"upperarm.r", {"upperarm.r", "lowerarm.r", "wrist.r", "hand.r"}},
      {"head", {"head"}},
      {"upperleg.l", {"upperleg.l", "lowerleg.l", "foot.l", "toes.l"}},
      {"upperleg.r", {"upperleg.r", "lowerleg.r", "foot.r", "toes.r"}},
  };
  EXPECT_EQ(chain_specs(s, a), expected);
  EXPECT_EQ(a.control_bone[s.find("handslot.l")], 1);
  EXPECT_EQ(a.control_bone[s.find("handslot.r")], 1);
  int controls = 0;
  for (auto c : a.control_bone) controls += c;
  EXPECT_EQ(controls, 2);
  // The mannequin itself has the same chains.
  EXPECT_EQ(chains_of("kaykit_mannequin/manny_med_mod.gltf"), expected);

  // Without the reference the animation file (no meshes) has no control bones: handslot ends the arm.
  const Armature b = build_armature(anim).take();
  expected[2].joints.push_back("handslot.l");
  expected[3].joints.push_back("handslot.r");
  EXPECT_EQ(chain_specs(s, b), expected);
}

// ---- Canonical frame (docs/method.md §1) ----


void expect_axis(const glm::vec3& v, const glm::vec3& axis, const std::string& what) {
  EXPECT_NEAR(v.x, axis.x, 1e-5f) << what;
  EXPECT_NEAR(v.y, axis.y, 1e-5f) << what;
  EXPECT_NEAR(v.z, axis.z, 1e-5f) << what;
}

TEST(CanonicalFrame, EveryBundledCharacterFacesPlusZ) {
  for (const testing::BundledFile& f : testing::kBundledFiles) {
    SCOPED_TRACE(f.file);
    const Character ch = load_or_fail(f.file);
    Character reference;
    ArmatureOptions options;
    if (f.reference) {
      reference = load_or_fail(f.reference);
      options.reference = &reference.skeleton;
    }
    const Rig rig = make_rig(ch, options).take();
    expect_axis(rig.frame.up, {0, 1, 0}, "up");
    expect_axis(rig.frame.forward, {0, 0, 1}, "forward");
    expect_axis(rig.frame.left, {1, 0, 0}, "left");
    EXPECT_TRUE(rig.frame.forward_from_cue);
    const float height = rest_height(ch.skeleton);
    EXPECT_NEAR(rig.frame.height, height, 1e-4f * height);
    // The canonical origin is on the lowest rest joint's level, under the pelvis.
    const glm::vec3 pelvis = rig.frame.point(glm::vec3(ch.skeleton.bind_world[rig.armature.pelvis][3]));
    EXPECT_NEAR(pelvis.x, 0.0f, 1e-5f);
    EXPECT_NEAR(pelvis.z, 0.0f, 1e-5f);
    EXPECT_GT(pelvis.y, 0.0f);
  }
}

TEST(CanonicalFrame, FoxIsLongerThanTallAndStillStandsOnPlusY) {
  const Character fox = load_or_fail("Fox.glb");
  const Rig rig = make_rig(fox).take();
  float lo = 1e30f, hi = -1e30f;
  for (const glm::vec3& p : rest_positions(fox.skeleton)) lo = std::min(lo, p.z), hi = std::max(hi, p.z);
  EXPECT_GT(hi - lo, rest_height(fox.skeleton));
  expect_axis(rig.frame.up, {0, 1, 0}, "up");
  expect_axis(rig.frame.forward, {0, 0, 1}, "forward");
  EXPECT_TRUE(rig.frame.forward_from_cue);
}

TEST(CanonicalFrame, FollowsTheCharacterWhenItsWorldIsRotated) {
  for (const char* file : {"cmu_01_01.bvh", "rigify_human.glb", "RobotExpressive.glb", "Fox.glb"}) {
    SCOPED_TRACE(file);
    const Character ch = load_or_fail(file);
    const Character turned = testing::with_world_transform(ch, testing::rotation_about({0, 1, 0}, 90.0f));
    const Rig rig = make_rig(turned).take();
    expect_axis(rig.frame.up, {0, 1, 0}, "up");
    expect_axis(rig.frame.forward, {1, 0, 0}, "forward");  // +Z turned 90 degrees about +Y
    expect_axis(rig.frame.left, {0, 0, -1}, "left");
    EXPECT_TRUE(rig.frame.forward_from_cue);

    // Z-up: the world turned so +Y goes to +Z, with up given.
    const Character z_up = testing::with_world_transform(ch, testing::y_up_to_z_up());
    CanonicalOptions co;
    co.up = glm::vec3(0, 0, 1);
    const Rig zr = make_rig(z_up, {}, co).take();
    expect_axis(zr.frame.up, {0, 0, 1}, "up");
    expect_axis(zr.frame.forward, {0, -1, 0}, "forward");
    expect_axis(zr.frame.left, {1, 0, 0}, "left");
    EXPECT_NEAR(zr.frame.height, rest_height(ch.skeleton), 1e-4f * rest_height(ch.skeleton));
    // A rest joint has the same canonical position either way.
    const Rig base = make_rig(ch).take();
    for (int j = 0; j < ch.skeleton.joint_count(); ++j) {
      const glm::vec3 a = base.frame.point(glm::vec3(ch.skeleton.bind_world[j][3]));
      const glm::vec3 b = rig.frame.point(glm::vec3(turned.skeleton.bind_world[j][3]));
      const glm::vec3 c = zr.frame.point(glm::vec3(z_up.skeleton.bind_world[j][3]));
      EXPECT_LT(glm::length(a - b), 1e-4f) << ch.skeleton.names[j];
      EXPECT_LT(glm::length(a - c), 1e-4f) << ch.skeleton.names[j];
    }
  }
}

TEST(CanonicalFrame, OverridesWin) {
  const Character ch = load_or_fail("cmu_01_01.bvh");
  CanonicalOptions co;
  co.forward = glm::vec3(-1, 0, 0);
  const Rig rig = make_rig(ch, {}, co).take();
  expect_axis(rig.frame.forward, {-1, 0, 0}, "forward");
  expect_axis(rig.frame.left, {0, 0, 1}, "left");  // left = up x forward
  EXPECT_FALSE(rig.frame.forward_from_cue);
  EXPECT_EQ(parse_axis("-z"), glm::vec3(0, 0, -1));
  EXPECT_EQ(parse_axis("+X"), glm::vec3(1, 0, 0));
  EXPECT_EQ(parse_axis("y"), glm::vec3(0, 1, 0));
  EXPECT_FALSE(parse_axis("w").has_value());
  EXPECT_FALSE(parse_axis("").has_value());
}

}  // namespace
}  // namespace chainshift
