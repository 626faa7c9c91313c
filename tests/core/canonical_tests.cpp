// The canonical frame (docs/method.md §1) on every character the project ships, humanoid or not, as read
// from its file and on copies turned about up: up, facing and left agree with the hand-labelled
// landmarks (every bundled file faces +Z with +Y up and its left at +X once its node transforms
// are applied), and the frame turns with the character, so no world-axis default decides.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <string>

#include "chainshift/canonical.h"
#include "chainshift/matching.h"
#include "rig_transforms.h"

namespace chainshift {
namespace {

using testing::load_or_fail;

// Every file under tests/data with a skeleton, with its facing as labelled (all +Z).
struct FacingCase {
  const char* file;
  const char* kind;
};
constexpr FacingCase kEveryCharacter[] = {
    {"cmu_01_01.bvh", "biped"},
    {"cesiumman_walk.bvh", "biped"},
    {"fox_run.bvh", "quadruped"},
    {"cesiumman/CesiumMan.gltf", "biped"},
    {"Fox.glb", "quadruped"},
    {"RobotExpressive.glb", "biped"},
    {"kaykit_mannequin/manny_med_mod.gltf", "biped"},
    {"KayKit_Rig_Medium_MovementBasic.glb", "biped"},
    {"rigify_human.glb", "biped"},
    {"rigify_basic_human_tpose_cm.glb", "biped"},
    {"quaternius/Wolf.glb", "quadruped"},
    {"quaternius/Horse.glb", "quadruped"},
    {"quaternius/Stag.glb", "quadruped"},
    {"quaternius/Trex.glb", "biped with a horizontal body"},
    {"quaternius/Apatosaurus.glb", "quadruped"},
    {"quaternius/Spider.glb", "eight legs"},
    {"quaternius/George.glb", "biped, reverse-jointed legs"},
    {"quaternius/Adventurer_Man.glb", "biped"},
};

float degrees_between(const glm::vec3& a, const glm::vec3& b) {
  return glm::degrees(std::acos(std::clamp(glm::dot(glm::normalize(a), glm::normalize(b)), -1.0f, 1.0f)));
}

class CanonicalEveryCharacter : public ::testing::TestWithParam<FacingCase> {};

TEST_P(CanonicalEveryCharacter, FacesPlusZWithLeftAtPlusXAsLabelled) {
  const Character ch = load_or_fail(GetParam().file);
  const Rig rig = make_rig(ch).take();
  SCOPED_TRACE(GetParam().kind);
  // Within the 2-degree snap every labelled frame is exact.
  EXPECT_EQ(rig.frame.up, glm::vec3(0, 1, 0));
  EXPECT_EQ(rig.frame.forward, glm::vec3(0, 0, 1));
  EXPECT_EQ(rig.frame.left, glm::vec3(1, 0, 0));
  EXPECT_TRUE(rig.frame.forward_from_cue);
  // The rigs are built mirrored: each joint's reflection lands within 1 % of height of a look-alike.
  EXPECT_LT(rig.frame.symmetry_cost, 0.01f);
  // No cue votes against the labelled facing on these files, and they sum clearly positive.
  float total = 0.0f;
  for (const auto& [cue, vote] : rig.frame.facing_votes) {
    EXPECT_GE(vote, -1e-4f) << cue;
    total += vote;
  }
  EXPECT_GT(total, 0.03f);  // decided at 0.02; the weakest, Adventurer_Man (no toes, no clips), sums 0.044
}

TEST_P(CanonicalEveryCharacter, TurnsWithTheCharacterAboutUp) {
  const Character ch = load_or_fail(GetParam().file);
  for (float turn : {90.0f, 217.0f}) {
    SCOPED_TRACE(std::to_string(turn) + " degrees");
    const glm::mat4 r = testing::rotation_about({0, 1, 0}, turn);
    const Character turned = testing::with_world_transform(ch, r);
    const Rig rig = make_rig(turned).take();
    const glm::vec3 forward = glm::vec3(r * glm::vec4(0, 0, 1, 0));
    const glm::vec3 left = glm::vec3(r * glm::vec4(1, 0, 0, 0));
    EXPECT_LT(degrees_between(rig.frame.forward, forward), 0.5f);
    EXPECT_LT(degrees_between(rig.frame.left, left), 0.5f);
    EXPECT_LT(degrees_between(rig.frame.up, {0, 1, 0}), 1e-3f);
  }
}

std::string case_name(const ::testing::TestParamInfo<FacingCase>& info) {
  std::string name;
  for (const char* c = info.param.file; *c; ++c) name.push_back(std::isalnum(static_cast<unsigned char>(*c)) ? *c : '_');
  return name;
}

INSTANTIATE_TEST_SUITE_P(Files, CanonicalEveryCharacter, ::testing::ValuesIn(kEveryCharacter), case_name);

// The front and hind legs of a quadruped look alike, but the plane between them would take the
// head onto the tail: the mirror plane chosen is the sagittal one, whose cost is near zero.
TEST(CanonicalFrame, FrontAndHindLegsAreNotAMirrorPair) {
  const Character wolf = load_or_fail("quaternius/Wolf.glb");
  const Rig rig = make_rig(wolf).take();
  EXPECT_EQ(rig.frame.left, glm::vec3(1, 0, 0));
  EXPECT_LT(rig.frame.symmetry_cost, 1e-3f);
}

}  // namespace
}  // namespace chainshift
