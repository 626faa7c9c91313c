// Clip sampling (STEP, LINEAR, CUBICSPLINE, clamping, defaults, ancestor channels), dense sampling,
// and the dense -> clip round trip, on skeletons and clips built in code.
#include "chainshift/clip.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/quaternion.hpp>

#include "../test_util.h"
#include "chainshift/skeleton.h"

namespace chainshift {
namespace {

using testing::expect_mat4_near;
using testing::expect_vec3_near;

constexpr float kPi = 3.14159265358979f;
float radians(float degrees) { return degrees * kPi / 180.0f; }

// A chain of `n` joints, each 1 unit above its parent, bind = rest = node pose.
Skeleton make_chain(int n) {
  Skeleton s;
  for (int j = 0; j < n; ++j) {
    s.names.push_back("joint" + std::to_string(j));
    s.parents.push_back(j - 1);
    Transform t;
    t.translation = j == 0 ? glm::vec3(0.0f) : glm::vec3(0.0f, 1.0f, 0.0f);
    s.rest_local.push_back(t);
  }
  s.node_local = s.rest_local;
  s.bind_world.resize(n);
  local_to_world(s, s.rest_local, s.ancestor_world, s.bind_world);
  for (const glm::mat4& b : s.bind_world) s.offset.push_back(glm::inverse(b));
  s.deforms.assign(n, 1);
  s.end_site.assign(n, 0);
  return s;
}

Channel make_channel(int target, ChannelPath path, Interpolation interpolation, std::vector<float> times,
                     std::vector<float> values) {
  return Channel{target, path, interpolation, std::move(times), std::move(values)};
}

std::vector<float> quat_values(const glm::quat& q) { return {q.x, q.y, q.z, q.w}; }

Clip make_clip(std::vector<Channel> channels) {
  Clip c;
  c.name = "test";
  c.channels = std::move(channels);
  std::vector<float> times;
  for (const Channel& ch : c.channels) times.insert(times.end(), ch.times.begin(), ch.times.end());
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  c.frame_times = times;
  c.duration = times.empty() ? 0.0f : times.back();
  return c;
}

struct Pose {
  std::vector<Transform> local;
  glm::mat4 ancestor_world{1.0f};
};

Pose sample(const Skeleton& s, const Clip& c, float t) {
  Pose p;
  p.local.resize(s.joint_count());
  sample_clip(s, c, t, p.local, p.ancestor_world);
  return p;
}

// Same rotation: q and -q are equal.
bool same_rotation(const glm::quat& a, const glm::quat& b, float tol = 1e-5f) {
  return std::abs(std::abs(glm::dot(a, b)) - 1.0f) <= tol;
}


// Rotation angle about +Z (degrees) of a rotation known to be about Z.
float z_angle_degrees(const glm::quat& q) {
  const glm::vec3 x = q * glm::vec3(1, 0, 0);
  return std::atan2(x.y, x.x) * 180.0f / kPi;
}

TEST(ClipSample, StepHoldsTheLeftKey) {
  const Skeleton s = make_chain(1);
  const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kStep, {0.0f, 1.0f, 2.0f},
                                         {0, 0, 0, 10, 20, 30, -5, -5, -5})});
  EXPECT_EQ(sample(s, c, 0.0f).local[0].translation, glm::vec3(0, 0, 0));
  EXPECT_EQ(sample(s, c, 0.5f).local[0].translation, glm::vec3(0, 0, 0));
  EXPECT_EQ(sample(s, c, 0.999f).local[0].translation, glm::vec3(0, 0, 0));
  EXPECT_EQ(sample(s, c, 1.0f).local[0].translation, glm::vec3(10, 20, 30));
  EXPECT_EQ(sample(s, c, 1.7f).local[0].translation, glm::vec3(10, 20, 30));
  EXPECT_EQ(sample(s, c, 2.0f).local[0].translation, glm::vec3(-5, -5, -5));
}

TEST(ClipSample, StepRotationHoldsTheLeftKey) {
  const Skeleton s = make_chain(1);
  const glm::quat q1 = glm::angleAxis(radians(90.0f), glm::vec3(0, 0, 1));
  std::vector<float> v = quat_values(glm::quat(1, 0, 0, 0));
  const std::vector<float> v1 = quat_values(q1);
  v.insert(v.end(), v1.begin(), v1.end());
  const Clip c = make_clip({make_channel(0, ChannelPath::kRotation, Interpolation::kStep, {0.0f, 1.0f}, v)});
  EXPECT_TRUE(same_rotation(sample(s, c, 0.9f).local[0].rotation, glm::quat(1, 0, 0, 0)));
  EXPECT_TRUE(same_rotation(sample(s, c, 1.0f).local[0].rotation, q1));
}

TEST(ClipSample, LinearTranslationLerps) {
  const Skeleton s = make_chain(1);
  const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {1.0f, 3.0f},
                                         {0, 2, -4, 8, 6, 4})});
  expect_vec3_near(sample(s, c, 1.5f).local[0].translation, {2, 3, -2}, 1e-6f);  // u = 0.25
  expect_vec3_near(sample(s, c, 2.0f).local[0].translation, {4, 4, 0}, 1e-6f);   // u = 0.5
  expect_vec3_near(sample(s, c, 3.0f).local[0].translation, {8, 6, 4}, 0.0f);
}

TEST(ClipSample, LinearScaleLerps) {
  const Skeleton s = make_chain(1);
  const Clip c = make_clip(
      {make_channel(0, ChannelPath::kScale, Interpolation::kLinear, {0.0f, 1.0f}, {1, 1, 1, 3, 2, 0.5f})});
  expect_vec3_near(sample(s, c, 0.5f).local[0].scale, {2, 1.5f, 0.75f}, 1e-6f);
}

TEST(ClipSample, LinearRotationIsSlerp) {
  const Skeleton s = make_chain(1);
  const glm::quat q0(1, 0, 0, 0);
  const glm::quat q1 = glm::angleAxis(radians(170.0f), glm::vec3(0, 0, 1));
  std::vector<float> v = quat_values(q0);
  const std::vector<float> v1 = quat_values(q1);
  v.insert(v.end(), v1.begin(), v1.end());
  const Clip c = make_clip({make_channel(0, ChannelPath::kRotation, Interpolation::kLinear, {0.0f, 1.0f}, v)});

  const glm::quat half = sample(s, c, 0.5f).local[0].rotation;
  EXPECT_TRUE(same_rotation(half, glm::angleAxis(radians(85.0f), glm::vec3(0, 0, 1))));
  EXPECT_NEAR(z_angle_degrees(half), 85.0f, 1e-3f);
  EXPECT_NEAR(glm::length(half), 1.0f, 1e-6f);

  // At u = 0.5 a normalised component lerp gives the same bisector, so u = 0.25 is what tells them
  // apart: slerp gives 42.5 degrees, a normalised lerp about 35.8.
  const glm::quat quarter = sample(s, c, 0.25f).local[0].rotation;
  EXPECT_NEAR(z_angle_degrees(quarter), 42.5f, 1e-3f);
  const glm::quat nlerp = glm::normalize(q0 * 0.75f + q1 * 0.25f);
  EXPECT_GT(std::abs(z_angle_degrees(nlerp) - 42.5f), 5.0f);  // the check above would catch an nlerp
  EXPECT_NEAR(z_angle_degrees(sample(s, c, 0.75f).local[0].rotation), 127.5f, 1e-3f);
}

TEST(ClipSample, LinearRotationTakesTheShortPathAcrossHemispheres) {
  const Skeleton s = make_chain(1);
  const glm::quat q0 = glm::angleAxis(radians(10.0f), glm::vec3(0, 0, 1));
  const glm::quat q1 = -glm::angleAxis(radians(50.0f), glm::vec3(0, 0, 1));  // same rotation, other hemisphere
  ASSERT_LT(glm::dot(q0, q1), 0.0f);
  std::vector<float> v = quat_values(q0);
  const std::vector<float> v1 = quat_values(q1);
  v.insert(v.end(), v1.begin(), v1.end());
  const Clip c = make_clip({make_channel(0, ChannelPath::kRotation, Interpolation::kLinear, {0.0f, 1.0f}, v)});
  // The long way round would pass through 190 degrees at u = 0.5.
  EXPECT_NEAR(z_angle_degrees(sample(s, c, 0.5f).local[0].rotation), 30.0f, 1e-3f);
  EXPECT_NEAR(z_angle_degrees(sample(s, c, 0.25f).local[0].rotation), 20.0f, 1e-3f);
}

TEST(ClipSample, LinearRotationNormalisesUnnormalisedKeys) {
  const Skeleton s = make_chain(1);
  const Clip c = make_clip({make_channel(0, ChannelPath::kRotation, Interpolation::kLinear, {0.0f, 1.0f},
                                         {0, 0, 0, 2,  // identity, length 2
                                          0, 0, 3 * std::sin(radians(45.0f)), 3 * std::cos(radians(45.0f))})});
  const glm::quat q = sample(s, c, 0.5f).local[0].rotation;
  EXPECT_NEAR(glm::length(q), 1.0f, 1e-6f);
  EXPECT_NEAR(z_angle_degrees(q), 45.0f, 1e-3f);
}

TEST(ClipSample, CubicSplineTranslationMatchesHermite) {
  const Skeleton s = make_chain(1);
  // Key 0 at t=0: in (9,9,9), value (1,0,-1), out (2,0,1). Key 1 at t=2: in (-1,0,0), value (3,4,5), out (9,9,9).
  const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kCubicSpline, {0.0f, 2.0f},
                                         {9, 9, 9, 1, 0, -1, 2, 0, 1, -1, 0, 0, 3, 4, 5, 9, 9, 9})});
  // t = 0.5: dt = 2, u = 0.25; h00 = 0.84375, h10 = 0.140625, h01 = 0.15625, h11 = -0.046875.
  // p = h00*p0 + h10*dt*out0 + h01*p1 + h11*dt*in1.
  //   x: 0.84375*1 + 0.28125*2 + 0.15625*3 - 0.09375*(-1) = 1.96875
  //   y: 0 + 0 + 0.15625*4 + 0 = 0.625
  //   z: -0.84375 + 0.28125*1 + 0.15625*5 + 0 = 0.21875
  expect_vec3_near(sample(s, c, 0.5f).local[0].translation, {1.96875f, 0.625f, 0.21875f}, 1e-5f);
  expect_vec3_near(sample(s, c, 0.0f).local[0].translation, {1, 0, -1}, 0.0f);
  expect_vec3_near(sample(s, c, 2.0f).local[0].translation, {3, 4, 5}, 0.0f);
  expect_vec3_near(sample(s, c, 5.0f).local[0].translation, {3, 4, 5}, 0.0f);   // clamped: the value, not a tangent
  expect_vec3_near(sample(s, c, -1.0f).local[0].translation, {1, 0, -1}, 0.0f);
}

TEST(ClipSample, CubicSplineRotationIsUnit) {
  const Skeleton s = make_chain(1);
  const glm::quat q1 = glm::angleAxis(radians(120.0f), glm::normalize(glm::vec3(1, 1, 0)));
  std::vector<float> v = {0.3f, -0.2f, 0.1f, 0.5f,  // in-tangent
                          0, 0, 0, 1,               // value: identity
                          1.5f, 0.7f, -0.4f, 0.2f};  // out-tangent
  const std::vector<float> v1 = quat_values(q1);
  v.insert(v.end(), {-0.8f, 0.9f, 0.3f, -0.6f});
  v.insert(v.end(), v1.begin(), v1.end());
  v.insert(v.end(), {0.1f, 0.1f, 0.1f, 0.1f});
  const Clip c = make_clip({make_channel(0, ChannelPath::kRotation, Interpolation::kCubicSpline, {0.0f, 1.0f}, v)});
  for (float t : {0.0f, 0.1f, 0.33f, 0.5f, 0.77f, 1.0f, 2.0f}) {
    const glm::quat q = sample(s, c, t).local[0].rotation;
    EXPECT_NEAR(glm::length(q), 1.0f, 1e-5f) << "t = " << t;
  }
  EXPECT_TRUE(same_rotation(sample(s, c, 1.0f).local[0].rotation, q1));
  EXPECT_TRUE(same_rotation(sample(s, c, 0.0f).local[0].rotation, glm::quat(1, 0, 0, 0)));
}

TEST(ClipSample, TimesOutsideTheKeysClamp) {
  const Skeleton s = make_chain(1);
  const glm::quat q0 = glm::angleAxis(radians(20.0f), glm::vec3(1, 0, 0));
  const glm::quat q1 = glm::angleAxis(radians(80.0f), glm::vec3(1, 0, 0));
  std::vector<float> rv = quat_values(q0);
  const std::vector<float> rv1 = quat_values(q1);
  rv.insert(rv.end(), rv1.begin(), rv1.end());
  const Clip c = make_clip(
      {make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {0.5f, 1.5f}, {1, 2, 3, 4, 5, 6}),
       make_channel(0, ChannelPath::kRotation, Interpolation::kLinear, {0.5f, 1.5f}, rv)});
  for (float t : {-10.0f, 0.0f, 0.5f}) {
    const Pose p = sample(s, c, t);
    EXPECT_EQ(p.local[0].translation, glm::vec3(1, 2, 3)) << "t = " << t;
    EXPECT_TRUE(same_rotation(p.local[0].rotation, q0)) << "t = " << t;
  }
  for (float t : {1.5f, 2.0f, 100.0f}) {
    const Pose p = sample(s, c, t);
    EXPECT_EQ(p.local[0].translation, glm::vec3(4, 5, 6)) << "t = " << t;
    EXPECT_TRUE(same_rotation(p.local[0].rotation, q1)) << "t = " << t;
  }
}

TEST(ClipSample, SingleKeyChannelIsConstant) {
  const Skeleton s = make_chain(1);
  for (Interpolation interpolation : {Interpolation::kStep, Interpolation::kLinear}) {
    const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, interpolation, {0.7f}, {1, -2, 3})});
    for (float t : {-1.0f, 0.0f, 0.7f, 3.0f}) EXPECT_EQ(sample(s, c, t).local[0].translation, glm::vec3(1, -2, 3));
  }
  const Clip cubic =
      make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kCubicSpline, {0.7f},
                              {5, 5, 5, 1, -2, 3, 7, 7, 7})});
  for (float t : {-1.0f, 0.0f, 0.7f, 3.0f}) EXPECT_EQ(sample(s, cubic, t).local[0].translation, glm::vec3(1, -2, 3));
}

TEST(ClipSample, UnkeyedJointsAndComponentsTakeNodeLocal) {
  Skeleton s = make_chain(3);
  // The node pose differs from the bind pose (as in RobotExpressive): the node pose is what counts.
  s.node_local[1].translation = {0.5f, 2.0f, 0.0f};
  s.node_local[1].rotation = glm::angleAxis(radians(30.0f), glm::vec3(0, 1, 0));
  s.node_local[1].scale = {2.0f, 2.0f, 2.0f};
  s.node_local[2].translation = {0.0f, 3.0f, 1.0f};
  s.node_local[2].scale = {1.0f, 0.5f, 1.0f};
  const glm::quat q = glm::angleAxis(radians(45.0f), glm::vec3(0, 0, 1));
  const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f},
                                         {0, 0, 0, 0, 1, 0}),
                            make_channel(2, ChannelPath::kRotation, Interpolation::kLinear, {0.0f}, quat_values(q))});
  const Pose p = sample(s, c, 0.5f);
  // Joint 1: nothing keyed.
  EXPECT_EQ(p.local[1].translation, s.node_local[1].translation);
  EXPECT_EQ(p.local[1].rotation, s.node_local[1].rotation);
  EXPECT_EQ(p.local[1].scale, s.node_local[1].scale);
  // Joint 2: only rotation keyed; translation and scale from node_local.
  EXPECT_TRUE(same_rotation(p.local[2].rotation, q));
  EXPECT_EQ(p.local[2].translation, s.node_local[2].translation);
  EXPECT_EQ(p.local[2].scale, s.node_local[2].scale);
  // Joint 0: translation keyed, rotation and scale from node_local.
  expect_vec3_near(p.local[0].translation, {0, 0.5f, 0}, 1e-6f);
  EXPECT_EQ(p.local[0].rotation, s.node_local[0].rotation);
  // No ancestor channels: the rest ancestor transform.
  EXPECT_EQ(p.ancestor_world, s.ancestor_world);
}

TEST(ClipSample, OutputBufferIsOverwrittenEveryCall) {
  const Skeleton s = make_chain(2);
  const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f}, {1, 1, 1})});
  std::vector<Transform> local(2);
  local[1].translation = {99, 99, 99};  // left over from somewhere else
  glm::mat4 anc(5.0f);
  sample_clip(s, c, 0.0f, local, anc);
  EXPECT_EQ(local[1].translation, s.node_local[1].translation);
  EXPECT_EQ(anc, s.ancestor_world);
}

Skeleton with_ancestors(Skeleton s) {
  // Two nodes above the root, as in glTF exports: a Z-up rotation, then a scaled armature.
  AncestorNode z_up{"Z_UP", {}};
  z_up.rest.rotation = glm::angleAxis(radians(-90.0f), glm::vec3(1, 0, 0));
  AncestorNode armature{"Armature", {}};
  armature.rest.scale = glm::vec3(0.01f);
  armature.rest.translation = {0.0f, 0.0f, 1.0f};
  s.ancestors = {z_up, armature};
  s.ancestor_world = z_up.rest.matrix() * armature.rest.matrix();
  return s;
}

TEST(ClipSample, AncestorChannelsChangeTheAncestorWorld) {
  const Skeleton s = with_ancestors(make_chain(2));
  // target -2 is ancestor 1 (the armature): animate its translation.
  const Clip c = make_clip({make_channel(-2, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f},
                                         {0, 0, 0, 4, 0, 0})});
  const Pose p = sample(s, c, 0.5f);
  Transform armature = s.ancestors[1].rest;
  armature.translation = {2, 0, 0};
  expect_mat4_near(p.ancestor_world, s.ancestors[0].rest.matrix() * armature.matrix(), 1e-6f);
  EXPECT_NE(p.ancestor_world, s.ancestor_world);
  // Joints are untouched by ancestor channels.
  EXPECT_EQ(p.local[0].translation, s.node_local[0].translation);

  // target -1 is ancestor 0 (Z_UP): animate its rotation; the armature keeps its rest value.
  const glm::quat q = glm::angleAxis(radians(90.0f), glm::vec3(0, 1, 0));
  const Clip c0 = make_clip({make_channel(-1, ChannelPath::kRotation, Interpolation::kStep, {0.0f}, quat_values(q))});
  Transform z_up = s.ancestors[0].rest;
  z_up.rotation = q;
  expect_mat4_near(sample(s, c0, 0.0f).ancestor_world, z_up.matrix() * s.ancestors[1].rest.matrix(), 1e-6f);
}

TEST(ClipSample, OutOfRangeTargetsAreIgnored) {
  const Skeleton s = with_ancestors(make_chain(2));
  const Clip c = make_clip({make_channel(7, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f}, {1, 1, 1}),
                            make_channel(-9, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f}, {1, 1, 1}),
                            make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {}, {})});
  const Pose p = sample(s, c, 0.0f);
  EXPECT_EQ(p.local[0].translation, s.node_local[0].translation);
  EXPECT_EQ(p.local[1].translation, s.node_local[1].translation);
  expect_mat4_near(p.ancestor_world, s.ancestor_world, 1e-7f);
}

TEST(ClipDense, AtRateFrameCountAndTimes) {
  const Skeleton s = make_chain(2);
  const Clip c = make_clip(
      {make_channel(1, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 2.0f}, {0, 0, 0, 2, 0, 0})});
  const DenseClip d = sample_dense_at_rate(s, c, 24.0f);
  ASSERT_EQ(d.frames, 49);
  EXPECT_EQ(d.joints, 2);
  ASSERT_EQ(d.times.size(), 49u);
  EXPECT_EQ(d.local.size(), 98u);
  EXPECT_EQ(d.ancestor_world.size(), 49u);
  for (int f = 0; f < d.frames; ++f) {
    EXPECT_NEAR(d.times[f], f / 24.0f, 1e-6f);
    EXPECT_NEAR(d.frame(f)[1].translation.x, d.times[f], 1e-5f);
  }
  EXPECT_NEAR(d.times.back(), 2.0f, 1e-6f);

  // Non-zero start: 0.5 .. 1.5 s at 10 fps.
  const Clip late = make_clip(
      {make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {0.5f, 1.5f}, {0, 0, 0, 1, 0, 0})});
  const DenseClip dl = sample_dense_at_rate(s, late, 10.0f);
  ASSERT_EQ(dl.frames, 11);
  EXPECT_NEAR(dl.times.front(), 0.5f, 1e-6f);
  EXPECT_NEAR(dl.times.back(), 1.5f, 1e-6f);

  // A rate that does not divide the duration stops at the last frame inside it.
  const DenseClip d7 = sample_dense_at_rate(s, c, 7.0f);  // 2 s * 7 = 14 steps exactly
  EXPECT_EQ(d7.frames, 15);
  const DenseClip d5 = sample_dense_at_rate(s, late, 2.5f);  // 1 s * 2.5 = 2.5 steps
  EXPECT_EQ(d5.frames, 3);
  EXPECT_LE(d5.times.back(), 1.5f);

  // Zero fps: one frame at the start.
  const DenseClip d0 = sample_dense_at_rate(s, late, 0.0f);
  ASSERT_EQ(d0.frames, 1);
  EXPECT_EQ(d0.times[0], 0.5f);
}

TEST(ClipDense, AtOwnFrameTimes) {
  const Skeleton s = make_chain(2);
  const Clip c = make_clip({make_channel(0, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 0.25f, 1.0f},
                                         {0, 0, 0, 1, 0, 0, 2, 0, 0})});
  const DenseClip d = sample_dense(s, c);
  ASSERT_EQ(d.frames, 3);
  EXPECT_EQ(d.times, c.frame_times);
  EXPECT_EQ(d.frame(1)[0].translation, glm::vec3(1, 0, 0));
  EXPECT_EQ(d.frame(2)[0].translation, glm::vec3(2, 0, 0));
}

TEST(ClipNominalFps, MedianSpacing) {
  Clip c;
  for (int k = 0; k <= 30; ++k) c.frame_times.push_back(k / 30.0f);
  EXPECT_NEAR(c.nominal_fps(), 30.0f, 1e-3f);
  c.frame_times.push_back(5.0f);  // one long gap does not move the median
  EXPECT_NEAR(c.nominal_fps(), 30.0f, 1e-3f);
  Clip bvh;
  for (int k = 0; k < 2752; ++k) bvh.frame_times.push_back(static_cast<float>(k * (1.0 / 120.0)));
  EXPECT_NEAR(bvh.nominal_fps(), 120.0f, 0.1f);
  Clip one;
  one.frame_times = {0.4f};
  EXPECT_EQ(one.nominal_fps(), 0.0f);
  EXPECT_EQ(Clip{}.nominal_fps(), 0.0f);
}

// A clip touching every path and interpolation, on a skeleton with ancestors.
Clip rich_clip() {
  const glm::quat a = glm::angleAxis(radians(10.0f), glm::normalize(glm::vec3(1, 2, 3)));
  const glm::quat b = glm::angleAxis(radians(150.0f), glm::normalize(glm::vec3(-1, 0, 2)));
  const glm::quat c = glm::angleAxis(radians(300.0f), glm::vec3(0, 1, 0));  // w < 0: crosses hemispheres
  std::vector<float> rot;
  for (const glm::quat& q : {a, b, c}) {
    const std::vector<float> v = quat_values(q);
    rot.insert(rot.end(), v.begin(), v.end());
  }
  return make_clip(
      {make_channel(0, ChannelPath::kTranslation, Interpolation::kCubicSpline, {0.0f, 1.0f},
                    {0, 0, 0, 0, 1, 0, 1, 2, 3, -1, 0, 0, 2, 1, 0, 0, 0, 0}),
       make_channel(1, ChannelPath::kRotation, Interpolation::kLinear, {0.0f, 0.4f, 1.0f}, rot),
       make_channel(2, ChannelPath::kScale, Interpolation::kStep, {0.0f, 0.5f}, {1, 1, 1, 2, 0.5f, 1}),
       make_channel(2, ChannelPath::kRotation, Interpolation::kStep, {0.0f, 0.5f},
                    {0, 0, 0, 1, 0, 0, std::sin(radians(20.0f)), std::cos(radians(20.0f))}),
       make_channel(-2, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f}, {0, 0, 0, 0, 3, 0})});
}

TEST(ClipFromDense, RoundTripReproducesPosesAtTheKeyedTimes) {
  const Skeleton s = with_ancestors(make_chain(3));
  const Clip original = rich_clip();
  const DenseClip dense = sample_dense_at_rate(s, original, 20.0f);
  ASSERT_EQ(dense.frames, 21);
  const Clip baked = clip_from_dense(s, "baked", dense);
  EXPECT_EQ(baked.name, "baked");
  EXPECT_EQ(baked.frame_times, dense.times);
  EXPECT_FLOAT_EQ(baked.duration, 1.0f);
  for (const Channel& ch : baked.channels) {
    EXPECT_EQ(ch.interpolation, Interpolation::kLinear);
    EXPECT_EQ(ch.times, dense.times);
    EXPECT_EQ(ch.values.size(), dense.times.size() * ch.components());
    EXPECT_GE(ch.target, 0);
  }
  // Translation and rotation on every joint, scale only on joint 2 (the one with non-unit scale).
  int scale_channels = 0;
  for (const Channel& ch : baked.channels)
    if (ch.path == ChannelPath::kScale) {
      ++scale_channels;
      EXPECT_EQ(ch.target, 2);
    }
  EXPECT_EQ(scale_channels, 1);
  EXPECT_EQ(baked.channels.size(), 3u * 2u + 1u);

  // Neighbouring rotation keys stay in one hemisphere, so LINEAR playback never takes a long way.
  for (const Channel& ch : baked.channels) {
    if (ch.path != ChannelPath::kRotation) continue;
    for (size_t k = 1; k < ch.times.size(); ++k) {
      const float* p = ch.values.data() + (k - 1) * 4;
      const float* q = p + 4;
      EXPECT_GE(p[0] * q[0] + p[1] * q[1] + p[2] * q[2] + p[3] * q[3], 0.0f) << "joint " << ch.target << " key " << k;
    }
  }

  const DenseClip again = sample_dense(s, baked, dense.times);
  ASSERT_EQ(again.frames, dense.frames);
  for (int f = 0; f < dense.frames; ++f)
    for (int j = 0; j < dense.joints; ++j) {
      const Transform& x = dense.frame(f)[j];
      const Transform& y = again.frame(f)[j];
      EXPECT_EQ(x.translation, y.translation) << "frame " << f << " joint " << j;
      EXPECT_EQ(x.scale, y.scale) << "frame " << f << " joint " << j;
      EXPECT_TRUE(same_rotation(x.rotation, y.rotation, 1e-6f)) << "frame " << f << " joint " << j;
    }
}

TEST(ClipFromDense, UnitScaleEverywhereWritesNoScaleChannel) {
  const Skeleton s = make_chain(2);
  const Clip c = make_clip({make_channel(1, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f},
                                         {0, 0, 0, 1, 1, 1})});
  const Clip baked = clip_from_dense(s, "x", sample_dense(s, c));
  for (const Channel& ch : baked.channels) EXPECT_NE(ch.path, ChannelPath::kScale);
  EXPECT_EQ(baked.channels.size(), 4u);
}

TEST(ClipWorld, WorldTransformsEqualLocalToWorldPerFrame) {
  const Skeleton s = with_ancestors(make_chain(3));
  const Clip c = rich_clip();
  const DenseClip d = sample_dense_at_rate(s, c, 10.0f);
  const std::vector<glm::mat4> world = world_transforms(s, d);
  ASSERT_EQ(world.size(), static_cast<size_t>(d.frames) * d.joints);
  std::vector<glm::mat4> expected(d.joints);
  bool ancestor_moved = false;
  for (int f = 0; f < d.frames; ++f) {
    local_to_world(s, d.frame(f), d.ancestor_world[f], expected);
    for (int j = 0; j < d.joints; ++j)
      EXPECT_EQ(world[static_cast<size_t>(f) * d.joints + j], expected[j]) << "frame " << f << " joint " << j;
    if (d.ancestor_world[f] != s.ancestor_world) ancestor_moved = true;
  }
  EXPECT_TRUE(ancestor_moved);  // the animated armature node reaches the world transforms
  // Hand check of the root at the last frame: the armature's keyed translation (0, 3, 0) replaces its
  // rest (0, 0, 1); the root's local translation is the cubic key value (2, 1, 0), scaled by 0.01;
  // Z_UP (-90 degrees about X) maps (x, y, z) to (x, z, -y): (0.02, 3.01, 0) -> (0.02, 0, -3.01).
  const glm::vec3 root_last(world[static_cast<size_t>(d.frames - 1) * d.joints][3]);
  expect_vec3_near(root_last, {0.02f, 0.0f, -3.01f}, 1e-5f);
}

}  // namespace
}  // namespace chainshift
