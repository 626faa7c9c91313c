// Transform decomposition, forward kinematics, rest height and Skeleton::validate.
#include "chainshift/skeleton.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "../test_util.h"
#include "chainshift/error.h"

namespace chainshift {
namespace {

using testing::expect_mat4_near;
using testing::expect_vec3_near;

constexpr float kPi = 3.14159265358979f;
float radians(float degrees) { return degrees * kPi / 180.0f; }


bool same_rotation(const glm::quat& a, const glm::quat& b, float tol = 1e-5f) {
  return std::abs(std::abs(glm::dot(a, b)) - 1.0f) <= tol;
}

// A valid skeleton built from local transforms: bind = rest = node pose.
Skeleton make_skeleton(std::vector<std::string> names, std::vector<int> parents, std::vector<Transform> local,
                       const glm::mat4& ancestor_world = glm::mat4(1.0f)) {
  Skeleton s;
  s.names = std::move(names);
  s.parents = std::move(parents);
  s.rest_local = std::move(local);
  s.node_local = s.rest_local;
  s.ancestor_world = ancestor_world;
  s.bind_world.resize(s.names.size());
  local_to_world(s, s.rest_local, s.ancestor_world, s.bind_world);
  for (const glm::mat4& b : s.bind_world) s.offset.push_back(glm::inverse(b));
  s.deforms.assign(s.names.size(), 1);
  s.end_site.assign(s.names.size(), 0);
  return s;
}

Transform trs(glm::vec3 t, glm::quat r = glm::quat(1, 0, 0, 0), glm::vec3 s = glm::vec3(1.0f)) {
  Transform x;
  x.translation = t;
  x.rotation = r;
  x.scale = s;
  return x;
}

TEST(Transform, MatrixIsTRS) {
  const Transform x = trs({1, 2, 3}, glm::angleAxis(radians(90.0f), glm::vec3(0, 0, 1)), {2, 3, 4});
  const glm::mat4 m = x.matrix();
  // T * R * S applied to (1, 1, 1): scale (2, 3, 4), rotate 90 about Z -> (-3, 2, 4), translate.
  expect_vec3_near(glm::vec3(m * glm::vec4(1, 1, 1, 1)), {-2, 4, 7}, 1e-5f);
  expect_mat4_near(m,
                   glm::translate(glm::mat4(1.0f), {1, 2, 3}) * glm::mat4_cast(x.rotation) *
                       glm::scale(glm::mat4(1.0f), {2, 3, 4}),
                   1e-6f);
  EXPECT_EQ(Transform{}.matrix(), glm::mat4(1.0f));
}

TEST(Transform, FromMatrixRoundTripWithNonUnitScale) {
  const Transform x = trs({1.5f, -2, 30}, glm::angleAxis(radians(40.0f), glm::normalize(glm::vec3(1, 2, 3))),
                          {2.0f, 0.5f, 3.0f});
  const Transform y = Transform::from_matrix(x.matrix());
  expect_vec3_near(y.translation, x.translation, 1e-5f);
  expect_vec3_near(y.scale, x.scale, 1e-5f);
  EXPECT_TRUE(same_rotation(y.rotation, x.rotation));
  expect_mat4_near(y.matrix(), x.matrix(), 1e-5f);
}

TEST(Transform, FromMatrixRoundTripWithUniformTinyScale) {
  // A cm-to-m armature node (0.01) as in many glTF exports.
  const Transform x = trs({0, 0, 0}, glm::angleAxis(radians(-90.0f), glm::vec3(1, 0, 0)), glm::vec3(0.01f));
  const Transform y = Transform::from_matrix(x.matrix());
  expect_vec3_near(y.scale, x.scale, 1e-7f);
  EXPECT_TRUE(same_rotation(y.rotation, x.rotation));
}

TEST(Transform, FromMatrixWithNegativeDeterminantFlipsX) {
  // Negative X scale: recovered exactly as given.
  const Transform x = trs({4, 5, 6}, glm::angleAxis(radians(70.0f), glm::normalize(glm::vec3(0, 1, 1))),
                          {-2.0f, 0.5f, 3.0f});
  const glm::mat4 m = x.matrix();
  ASSERT_LT(glm::determinant(m), 0.0f);
  const Transform y = Transform::from_matrix(m);
  expect_vec3_near(y.scale, x.scale, 1e-5f);
  EXPECT_TRUE(same_rotation(y.rotation, x.rotation));
  expect_mat4_near(y.matrix(), m, 1e-5f);

  // A Y mirror is expressed as an X flip plus a 180-degree turn about Z; the matrix is the same.
  const glm::mat4 mirror_y = glm::scale(glm::mat4(1.0f), {1.0f, -1.0f, 1.0f});
  const Transform z = Transform::from_matrix(mirror_y);
  EXPECT_LT(z.scale.x, 0.0f);
  EXPECT_GT(z.scale.y, 0.0f);
  EXPECT_GT(z.scale.z, 0.0f);
  EXPECT_NEAR(glm::length(z.rotation), 1.0f, 1e-6f);
  expect_mat4_near(z.matrix(), mirror_y, 1e-6f);

  // Mirror combined with a rotation and a translation.
  const glm::mat4 mixed = glm::translate(glm::mat4(1.0f), {-1, 2, 0.5f}) *
                          glm::mat4_cast(glm::angleAxis(radians(33.0f), glm::normalize(glm::vec3(3, -1, 2)))) *
                          glm::scale(glm::mat4(1.0f), {1.5f, 2.0f, -0.25f});
  expect_mat4_near(Transform::from_matrix(mixed).matrix(), mixed, 1e-5f);
}

// Three joints below a translated, uniformly scaled ancestor.
//   W  = translate(10, 0, 0) * scale(2)
//   J0 : T (0, 1, 0), R 90 deg about Z
//   J1 : T (1, 0, 0), R 90 deg about X
//   J2 : T (0, 1, 0)
// p0 = W (0, 1, 0)                            = (10, 2, 0)
// p1 = W (T0 + R0 T1) = W (0, 2, 0)            = (10, 4, 0)
// p2 = W (T0 + R0 (T1 + R1 T2)) = W (T0 + R0 (1, 0, 1)) = W (0, 2, 1) = (10, 4, 2)
TEST(LocalToWorld, ThreeJointChainUnderAnAncestor) {
  const glm::mat4 w = glm::translate(glm::mat4(1.0f), {10, 0, 0}) * glm::scale(glm::mat4(1.0f), glm::vec3(2.0f));
  const std::vector<Transform> local = {trs({0, 1, 0}, glm::angleAxis(radians(90.0f), glm::vec3(0, 0, 1))),
                                        trs({1, 0, 0}, glm::angleAxis(radians(90.0f), glm::vec3(1, 0, 0))),
                                        trs({0, 1, 0})};
  const Skeleton s = make_skeleton({"root", "mid", "tip"}, {-1, 0, 1}, local);
  std::vector<glm::mat4> global(3);
  local_to_world(s, local, w, global);
  expect_vec3_near(glm::vec3(global[0][3]), {10, 2, 0}, 1e-5f);
  expect_vec3_near(glm::vec3(global[1][3]), {10, 4, 0}, 1e-5f);
  expect_vec3_near(glm::vec3(global[2][3]), {10, 4, 2}, 1e-5f);
  // The tip's X axis: 2 * R0 * R1 * (1, 0, 0) = 2 * R0 (1, 0, 0) = (0, 2, 0).
  expect_vec3_near(glm::vec3(global[2][0]), {0, 2, 0}, 1e-5f);
  // Its Y axis: 2 * R0 * R1 * (0, 1, 0) = 2 * R0 (0, 0, 1) = (0, 0, 2).
  expect_vec3_near(glm::vec3(global[2][1]), {0, 0, 2}, 1e-5f);

  // Without the ancestor: the same chain at the origin, unscaled.
  local_to_world(s, local, glm::mat4(1.0f), global);
  expect_vec3_near(glm::vec3(global[2][3]), {0, 2, 1}, 1e-5f);
}

TEST(LocalToWorld, BranchesUseTheirOwnParent) {
  // root -> a, root -> b, a -> c: c follows a, not b (the joint before it).
  const std::vector<Transform> local = {trs({0, 0, 0}), trs({1, 0, 0}), trs({-1, 0, 0}), trs({0, 1, 0})};
  const Skeleton s = make_skeleton({"root", "a", "b", "c"}, {-1, 0, 0, 1}, local);
  std::vector<glm::mat4> global(4);
  local_to_world(s, local, glm::mat4(1.0f), global);
  expect_vec3_near(glm::vec3(global[3][3]), {1, 1, 0}, 1e-6f);
  EXPECT_EQ(s.children(0), (std::vector<int>{1, 2}));
  EXPECT_EQ(s.children(1), (std::vector<int>{3}));
  EXPECT_TRUE(s.children(3).empty());
  EXPECT_EQ(s.find("b"), 2);
  EXPECT_EQ(s.find("nope"), -1);
}

TEST(RestPositions, AreBindWorldTranslations) {
  const Skeleton s = make_skeleton({"root", "a"}, {-1, 0}, {trs({0, 1, 0}), trs({0, 0, 2})},
                                   glm::scale(glm::mat4(1.0f), glm::vec3(0.5f)));
  const std::vector<glm::vec3> p = rest_positions(s);
  ASSERT_EQ(p.size(), 2u);
  expect_vec3_near(p[0], {0, 0.5f, 0}, 1e-6f);
  expect_vec3_near(p[1], {0, 0.5f, 1}, 1e-6f);
}

TEST(RestHeight, ExcludesEndSites) {
  // hips at 1.0, toe End Site below the foot at -0.05, head End Site above the head at 1.9.
  Skeleton s = make_skeleton({"hips", "foot", "toe_end", "head", "head_end"}, {-1, 0, 1, 0, 3},
                             {trs({0, 1.0f, 0}), trs({0, -0.9f, 0.1f}), trs({0, -0.15f, 0.1f}), trs({0, 0.7f, 0}),
                              trs({0, 0.2f, 0})});
  EXPECT_NEAR(rest_height(s), 1.95f, 1e-5f);  // all joints count while none is an End Site
  s.end_site[2] = 1;
  s.end_site[4] = 1;
  EXPECT_NEAR(rest_height(s), 1.6f, 1e-5f);  // foot at 0.1 .. head at 1.7
}

TEST(RestHeight, MeasuresWorldUpAfterTheAncestors) {
  // A Z-up file: the joints stand along +Z locally, the ancestor turns them to +Y.
  const glm::mat4 z_up = glm::mat4_cast(glm::angleAxis(radians(-90.0f), glm::vec3(1, 0, 0)));
  const Skeleton s = make_skeleton({"root", "head"}, {-1, 0}, {trs({0, 0, 0}), trs({0, 0, 1.8f})}, z_up);
  EXPECT_NEAR(rest_height(s), 1.8f, 1e-5f);
}

TEST(RestHeight, SingleJointIsZero) {
  const Skeleton s = make_skeleton({"root"}, {-1}, {trs({0, 5, 0})});
  EXPECT_EQ(rest_height(s), 0.0f);
}

Skeleton valid_skeleton() {
  return make_skeleton({"Hips", "Spine", "Head"}, {-1, 0, 1}, {trs({0, 1, 0}), trs({0, 0.2f, 0}), trs({0, 0.5f, 0})});
}

// validate() throws an Error whose message holds every one of `parts`.
void expect_invalid(const Skeleton& s, const std::vector<std::string>& parts) {
  try {
    s.validate("assets/broken.glb");
    ADD_FAILURE() << "validate accepted an invalid skeleton";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("assets/broken.glb"), std::string::npos) << message;
    for (const std::string& p : parts)
      EXPECT_NE(message.find(p), std::string::npos) << "'" << p << "' not in: " << message;
  }
}

TEST(SkeletonValidate, AcceptsAValidSkeleton) { EXPECT_NO_THROW(valid_skeleton().validate("ok.glb")); }

TEST(SkeletonValidate, RejectsDuplicateNames) {
  Skeleton s = valid_skeleton();
  s.names[2] = "Spine";
  expect_invalid(s, {"Spine", "duplicate"});
}

TEST(SkeletonValidate, RejectsParentOrderViolations) {
  Skeleton s = valid_skeleton();
  s.parents[1] = 2;  // child before parent
  expect_invalid(s, {"Spine", "parent"});
  s = valid_skeleton();
  s.parents[2] = 2;  // its own parent
  expect_invalid(s, {"Head", "parent"});
  s = valid_skeleton();
  s.parents[2] = 7;  // out of range
  expect_invalid(s, {"Head", "parent"});
  s = valid_skeleton();
  s.parents[0] = 1;  // the root has a parent
  expect_invalid(s, {"Hips", "parent"});
  s = valid_skeleton();
  s.parents[1] = -1;  // a second root
  expect_invalid(s, {"Spine", "parent"});
}

TEST(SkeletonValidate, RejectsNonFiniteValues) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  Skeleton s = valid_skeleton();
  s.rest_local[1].translation.y = nan;
  expect_invalid(s, {"Spine", "finite"});
  s = valid_skeleton();
  s.node_local[2].rotation.w = nan;
  expect_invalid(s, {"Head", "finite"});
  s = valid_skeleton();
  s.rest_local[0].scale.z = inf;
  expect_invalid(s, {"Hips", "finite"});
  s = valid_skeleton();
  s.bind_world[2][3][0] = nan;
  expect_invalid(s, {"Head", "finite"});
  s = valid_skeleton();
  s.offset[1][0][0] = -inf;
  expect_invalid(s, {"Spine", "finite"});
  s = valid_skeleton();
  s.ancestor_world[1][1] = nan;
  expect_invalid(s, {"finite"});
}

TEST(SkeletonValidate, RejectsInconsistentSizes) {
  const auto check = [](auto mutate) {
    Skeleton s = valid_skeleton();
    mutate(s);
    expect_invalid(s, {"size"});
  };
  check([](Skeleton& s) { s.parents.pop_back(); });
  check([](Skeleton& s) { s.rest_local.pop_back(); });
  check([](Skeleton& s) { s.node_local.push_back({}); });
  check([](Skeleton& s) { s.bind_world.pop_back(); });
  check([](Skeleton& s) { s.offset.pop_back(); });
  check([](Skeleton& s) { s.deforms.pop_back(); });
  check([](Skeleton& s) { s.end_site.push_back(0); });
}

TEST(SkeletonValidate, RejectsAnEmptySkeleton) { expect_invalid(Skeleton{}, {"no joints"}); }

}  // namespace
}  // namespace chainshift
