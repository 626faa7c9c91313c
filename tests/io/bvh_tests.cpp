// BVH reader and writer: the bundled files, the §0 conventions, round trips and broken input.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>

#include "../../src/io/bvh_internal.h"
#include "chainshift/io.h"

namespace chainshift::io {
namespace {

namespace fs = std::filesystem;

std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

std::string read_all(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_all(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << text;
}

// A fresh folder under the system temp dir, removed with everything in it.
class TempDir {
 public:
  TempDir() {
    std::random_device rd;
    path_ = fs::temp_directory_path() / ("chainshift_bvh_tests_" + std::to_string(rd()) + std::to_string(rd()));
    fs::create_directories(path_);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path_, ec);
  }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  fs::path path_;
};

Character load(const std::string& path) {
  Result<Character> r = read_bvh(path);
  if (!r.ok()) ADD_FAILURE() << r.error().what();
  return std::move(r).take();
}

int count_end_sites(const Skeleton& s) { return static_cast<int>(std::count(s.end_site.begin(), s.end_site.end(), 1)); }

// World joint positions of every frame of the character's clip: [frame * joints + joint].
std::vector<glm::vec3> world_positions(const Character& c) {
  const DenseClip dense = sample_dense(c.skeleton, c.clips.at(0));
  const std::vector<glm::mat4> world = world_transforms(c.skeleton, dense);
  std::vector<glm::vec3> out(world.size());
  for (size_t i = 0; i < world.size(); ++i) out[i] = glm::vec3(world[i][3]);
  return out;
}

// Every position pair within tol_of_height * height; reports the worst one.
#define EXPECT_POSITIONS_NEAR(a, b, tol_of_height, height)                                                   \
  do {                                                                                                        \
    const auto& pa_ = (a);                                                                                    \
    const auto& pb_ = (b);                                                                                    \
    ASSERT_EQ(pa_.size(), pb_.size());                                                                        \
    float worst_ = 0.0f;                                                                                      \
    size_t at_ = 0;                                                                                           \
    for (size_t i_ = 0; i_ < pa_.size(); ++i_) {                                                              \
      const float d_ = glm::length(pa_[i_] - pb_[i_]);                                                        \
      if (!(d_ <= worst_)) worst_ = d_, at_ = i_;                                                             \
    }                                                                                                         \
    EXPECT_LE(worst_, (tol_of_height) * (height)) << "worst at entry " << at_ << ": " << worst_ / (height)   \
                                                  << " of height";                                            \
  } while (0)

// ---------------------------------------------------------------------------------------------
// The bundled files

TEST(BvhRead, CmuSkeletonAndClip) {
  const std::string path = data_path("cmu_01_01.bvh");
  const Character c = load(path);
  const Skeleton& s = c.skeleton;
  EXPECT_EQ(c.format, FileFormat::kBvh);
  EXPECT_EQ(c.path, path);
  ASSERT_EQ(s.joint_count(), 38);
  EXPECT_EQ(count_end_sites(s), 7);
  EXPECT_EQ(s.names[0], "Hips");
  EXPECT_EQ(s.parents[0], -1);
  EXPECT_FALSE(s.has_meshes);
  EXPECT_TRUE(s.ancestors.empty());
  EXPECT_EQ(s.ancestor_world, glm::mat4(1.0f));
  for (int j = 0; j < s.joint_count(); ++j) {
    EXPECT_LT(s.parents[j], j);
    EXPECT_EQ(s.deforms[j], s.end_site[j] ? 0 : 1) << s.names[j];
    EXPECT_EQ(s.rest_local[j].rotation, glm::quat(1, 0, 0, 0));
    EXPECT_EQ(s.rest_local[j].scale, glm::vec3(1.0f));
    const glm::mat4 id = s.bind_world[j] * s.offset[j];
    for (int k = 0; k < 4; ++k)
      for (int r = 0; r < 4; ++r) EXPECT_NEAR(id[k][r], k == r ? 1.0f : 0.0f, 1e-5f);
  }
  // File order is depth-first: Hips, LHipJoint, LeftUpLeg, ..., LeftToeBase, its End Site, RHipJoint.
  EXPECT_EQ(s.names[1], "LHipJoint");
  EXPECT_EQ(s.names[5], "LeftToeBase");
  EXPECT_EQ(s.names[6], "LeftToeBase_end");
  EXPECT_EQ(s.end_site[6], 1);
  EXPECT_EQ(s.parents[6], 5);
  EXPECT_EQ(s.names[7], "RHipJoint");
  EXPECT_EQ(s.parents[7], 0);
  const int up_leg = s.find("LeftUpLeg");
  ASSERT_GE(up_leg, 0);
  EXPECT_NEAR(s.bind_world[up_leg][3].x, 1.36306f, 1e-5f);
  EXPECT_NEAR(s.bind_world[up_leg][3].y, -1.79463f, 1e-5f);
  EXPECT_NEAR(s.bind_world[up_leg][3].z, 0.83929f, 1e-5f);

  ASSERT_EQ(c.clips.size(), 1u);
  const Clip& clip = c.clips[0];
  EXPECT_EQ(clip.name, "cmu_01_01");
  ASSERT_EQ(clip.frame_times.size(), 2752u);
  EXPECT_EQ(clip.frame_times[0], 0.0f);
  EXPECT_NEAR(clip.frame_times[1], 0.0083333f, 1e-9f);
  EXPECT_NEAR(clip.duration, 22.933f, 1e-3f);
  EXPECT_TRUE(c.notes.empty());
  // One rotation channel per real joint, one translation channel (the root).
  int rotations = 0, translations = 0;
  for (const Channel& ch : clip.channels) {
    EXPECT_EQ(ch.interpolation, Interpolation::kLinear);
    EXPECT_EQ(ch.times.size(), 2752u);
    EXPECT_EQ(ch.values.size(), 2752u * ch.components());
    (ch.path == ChannelPath::kRotation ? rotations : translations)++;
    if (ch.path == ChannelPath::kTranslation) {
      EXPECT_EQ(ch.target, 0);
    }
  }
  EXPECT_EQ(rotations, 31);
  EXPECT_EQ(translations, 1);
}

// The values of frame `frame` as the file lists them.
std::vector<double> motion_row(const std::string& text, int frame) {
  std::istringstream in(text.substr(text.find("Frame Time:")));
  std::string line;
  std::getline(in, line);
  for (int k = 0; k <= frame; ++k) std::getline(in, line);
  std::istringstream row(line);
  std::vector<double> values;
  for (double v; row >> v;) values.push_back(v);
  return values;
}

glm::dmat3 rot_x(double deg) {
  const double c = std::cos(glm::radians(deg)), s = std::sin(glm::radians(deg));
  return glm::transpose(glm::dmat3(1, 0, 0, 0, c, -s, 0, s, c));  // written row by row
}
glm::dmat3 rot_y(double deg) {
  const double c = std::cos(glm::radians(deg)), s = std::sin(glm::radians(deg));
  return glm::transpose(glm::dmat3(c, 0, s, 0, 1, 0, -s, 0, c));
}
glm::dmat3 rot_z(double deg) {
  const double c = std::cos(glm::radians(deg)), s = std::sin(glm::radians(deg));
  return glm::transpose(glm::dmat3(c, -s, 0, s, c, 0, 0, 0, 1));
}

double max_difference(const glm::dmat3& a, const glm::dmat3& b) {
  double d = 0.0;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) d = std::max(d, std::abs(a[c][r] - b[c][r]));
  return d;
}

TEST(BvhRead, CmuRootRotationComposesZYXInListedOrder) {
  const std::string path = data_path("cmu_01_01.bvh");
  const std::string text = read_all(path);
  const Character c = load(path);
  const Channel* root_rotation = nullptr;
  const Channel* root_translation = nullptr;
  for (const Channel& ch : c.clips[0].channels) {
    if (ch.target != 0) continue;
    (ch.path == ChannelPath::kRotation ? root_rotation : root_translation) = &ch;
  }
  ASSERT_NE(root_rotation, nullptr);
  ASSERT_NE(root_translation, nullptr);
  // A frame where all three root angles are well away from zero, so the order matters.
  int frame = -1;
  std::vector<double> row;
  for (int f = 0; f < 2752 && frame < 0; f += 50) {
    row = motion_row(text, f);
    ASSERT_EQ(row.size(), 96u);
    if (std::abs(row[3]) > 5 && std::abs(row[4]) > 5 && std::abs(row[5]) > 5) frame = f;
  }
  ASSERT_GE(frame, 0) << "no frame with three large root angles";
  // Root: Xposition Yposition Zposition Zrotation Yrotation Xrotation.
  const glm::dmat3 expected = rot_z(row[3]) * rot_y(row[4]) * rot_x(row[5]);
  const float* v = root_rotation->values.data() + 4 * frame;
  const glm::dmat3 got = glm::mat3_cast(glm::dquat(v[3], v[0], v[1], v[2]));  // stored x, y, z, w
  EXPECT_LT(max_difference(got, expected), 1e-6) << "frame " << frame;
  // The reversed order gives a visibly different rotation: the check above discriminates.
  EXPECT_GT(max_difference(got, rot_x(row[5]) * rot_y(row[4]) * rot_z(row[3])), 1e-2);
  const float* p = root_translation->values.data() + 3 * frame;
  EXPECT_FLOAT_EQ(p[0], static_cast<float>(row[0]));
  EXPECT_FLOAT_EQ(p[1], static_cast<float>(row[1]));
  EXPECT_FLOAT_EQ(p[2], static_cast<float>(row[2]));
}

TEST(BvhRead, CesiumManWalkCounts) {
  const Character c = load(data_path("cesiumman_walk.bvh"));
  EXPECT_EQ(c.skeleton.joint_count(), 19 + 5);
  EXPECT_EQ(count_end_sites(c.skeleton), 5);
  EXPECT_EQ(c.skeleton.names[0], "Skeleton_torso_joint_1");
  ASSERT_EQ(c.clips.size(), 1u);
  EXPECT_EQ(c.clips[0].name, "cesiumman_walk");
  EXPECT_EQ(c.clips[0].frame_times.size(), 48u);
  EXPECT_NEAR(c.clips[0].nominal_fps(), 24.0f, 1e-3f);
  EXPECT_NEAR(c.clips[0].duration, 2.0f, 1e-4f);
  // Every real joint has 6 channels: one rotation and one translation channel each.
  EXPECT_EQ(c.clips[0].channels.size(), 2u * 19u);
  EXPECT_TRUE(c.notes.empty());
}

TEST(BvhRead, FoxRunCounts) {
  const Character c = load(data_path("fox_run.bvh"));
  EXPECT_EQ(c.skeleton.joint_count(), 24 + 6);
  EXPECT_EQ(count_end_sites(c.skeleton), 6);
  EXPECT_EQ(c.skeleton.names[0], "_rootJoint");
  EXPECT_EQ(c.clips[0].frame_times.size(), 29u);
  EXPECT_NEAR(c.clips[0].nominal_fps(), 24.0f, 1e-3f);
  EXPECT_NEAR(c.clips[0].duration, 29 * 0.041667f, 1e-5f);
}

TEST(BvhRead, PositionChannelsReplaceTheOffset) {
  const Character c = load(data_path("cesiumman_walk.bvh"));
  const std::vector<glm::vec3> world = world_positions(c);
  // Root: OFFSET 0.499982 67.900009 -0.000016, frame 0 Yposition 64.399719. Added, it would be 132.3.
  EXPECT_NEAR(world[0].y, 64.399719f, 1e-4f);
  EXPECT_NEAR(world[0].x, -2.000011f, 1e-4f);
  // The feet stand on y = 0 (measured: lowest real joint at frame 0 is 3.37 cm, the ankle).
  float lowest = 1e9f;
  for (int j = 0; j < c.skeleton.joint_count(); ++j)
    if (!c.skeleton.end_site[j]) lowest = std::min(lowest, world[j].y);
  EXPECT_NEAR(lowest, 0.0f, 5.0f);
}

TEST(BvhRead, MissingFileIsAnError) {
  const Result<Character> r = read_bvh("/nonexistent/folder/walk.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.error().what()).find("/nonexistent/folder/walk.bvh"), std::string::npos);
}

// ---------------------------------------------------------------------------------------------
// Small hand-made files

constexpr const char* kSmall = R"(HIERARCHY
ROOT Root Bone
{
  OFFSET 1 2 3
  CHANNELS 5 Xposition Zposition Yrotation Xrotation Zrotation
  JOINT Arm{
    OFFSET 0 10 0
    CHANNELS 1 Zrotation
    End Site
    {
      OFFSET 0 5 0
    }
  }
  JOINT Arm_end
  {
    OFFSET 4 0 0
    CHANNELS 0
  }
}
MOTION
Frames: 2
Frame Time: 0.5
7 9 0 0 0 0
-1 -2 90 0 0 45
)";

TEST(BvhRead, PartialChannelSetsAndNames) {
  TempDir dir;
  const std::string path = dir.file("small.bvh");
  write_all(path, kSmall);
  const Character c = load(path);
  const Skeleton& s = c.skeleton;
  ASSERT_EQ(s.joint_count(), 4);
  EXPECT_EQ(s.names[0], "Root Bone");
  EXPECT_EQ(s.names[1], "Arm");
  // The End Site's natural name is taken by a real joint further down.
  EXPECT_EQ(s.names[2], "Arm_end2");
  EXPECT_EQ(s.end_site[2], 1);
  EXPECT_EQ(s.names[3], "Arm_end");
  EXPECT_EQ(s.end_site[3], 0);
  EXPECT_EQ(s.parents[3], 0);
  const Clip& clip = c.clips[0];
  EXPECT_EQ(clip.name, "small");
  EXPECT_FLOAT_EQ(clip.duration, 1.0f);
  ASSERT_EQ(clip.frame_times.size(), 2u);
  EXPECT_FLOAT_EQ(clip.frame_times[1], 0.5f);
  ASSERT_EQ(clip.channels.size(), 3u);  // root rotation, root translation, Arm rotation
  const Channel* translation = nullptr;
  const Channel* arm = nullptr;
  for (const Channel& ch : clip.channels) {
    if (ch.path == ChannelPath::kTranslation) translation = &ch;
    if (ch.target == 1) arm = &ch;
  }
  ASSERT_NE(translation, nullptr);
  ASSERT_NE(arm, nullptr);
  // Yposition is not a channel: it keeps the OFFSET's 2.
  EXPECT_EQ(std::vector<float>(translation->values.begin(), translation->values.end()),
            (std::vector<float>{7, 2, 9, -1, 2, -2}));
  EXPECT_EQ(arm->path, ChannelPath::kRotation);
  // Frame 1: Xposition -1, Zposition -2, Yrotation 90, Xrotation 0, Zrotation 0; Arm Zrotation 45.
  const glm::quat arm_1(arm->values[7], arm->values[4], arm->values[5], arm->values[6]);
  EXPECT_NEAR(glm::degrees(glm::angle(arm_1)), 45.0f, 1e-4f);
  EXPECT_NEAR(glm::axis(arm_1).z, 1.0f, 1e-5f);

  const DenseClip dense = sample_dense(s, clip);
  const std::vector<glm::mat4> world = world_transforms(s, dense);
  const glm::mat4* f1 = world.data() + 4;
  const glm::vec3 root(-1, 2, -2);
  EXPECT_NEAR(glm::length(glm::vec3(f1[0][3]) - root), 0.0f, 1e-5f);
  // Y(90) leaves the arm's +Y offset alone and turns the root's +X child towards -Z.
  const glm::vec3 arm_pos = root + glm::vec3(0, 10, 0);
  EXPECT_NEAR(glm::length(glm::vec3(f1[1][3]) - arm_pos), 0.0f, 1e-5f);
  EXPECT_NEAR(glm::length(glm::vec3(f1[3][3]) - (root + glm::vec3(0, 0, -4))), 0.0f, 1e-5f);
  // Z(45) tips the End Site's +Y offset towards -X, then Y(90) turns -X into +Z.
  const glm::vec3 tip = arm_pos + 5.0f * glm::vec3(0.0f, std::sqrt(0.5f), std::sqrt(0.5f));
  EXPECT_NEAR(glm::length(glm::vec3(f1[2][3]) - tip), 0.0f, 1e-5f);
}

// ---------------------------------------------------------------------------------------------
// Euler decomposition

TEST(BvhEuler, ParsesAxisOrders) {
  EXPECT_EQ(bvh_detail::parse_axis_order("ZYX"), (bvh_detail::AxisOrder{2, 1, 0}));
  EXPECT_EQ(bvh_detail::parse_axis_order("xyz"), (bvh_detail::AxisOrder{0, 1, 2}));
  EXPECT_FALSE(bvh_detail::parse_axis_order("XXY"));
  EXPECT_FALSE(bvh_detail::parse_axis_order("XY"));
  EXPECT_FALSE(bvh_detail::parse_axis_order("XYW"));
  EXPECT_FALSE(bvh_detail::parse_axis_order(""));
}

TEST(BvhEuler, DecompositionRoundTripsEveryOrderIncludingGimbalLock) {
  const char* orders[] = {"XYZ", "XZY", "YXZ", "YZX", "ZXY", "ZYX"};
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> angle(-3.14159, 3.14159);
  const double half_pi = 1.5707963267948966;
  const double middles[] = {half_pi, -half_pi, half_pi - 1e-7, -half_pi + 1e-9, half_pi - 1e-4, 0.0};
  for (const char* text : orders) {
    const bvh_detail::AxisOrder order = *bvh_detail::parse_axis_order(text);
    std::vector<glm::dvec3> cases;
    for (int k = 0; k < 200; ++k) cases.emplace_back(angle(rng), angle(rng) / 2, angle(rng));
    for (double b : middles) cases.emplace_back(angle(rng), b, angle(rng));
    cases.emplace_back(0.0, 0.0, 0.0);
    for (const glm::dvec3& e : cases) {
      const glm::dquat q = bvh_detail::quat_from_euler(e, order);
      const glm::dvec3 back = bvh_detail::euler_from_quat(q, order);
      EXPECT_LE(std::abs(back.y), half_pi + 1e-12);
      const glm::dquat q2 = bvh_detail::quat_from_euler(back, order);
      EXPECT_NEAR(std::abs(glm::dot(q, q2)), 1.0, 1e-12) << text << " " << e.x << " " << e.y << " " << e.z;
    }
  }
}

TEST(BvhEuler, QuatFromEulerMatchesTheListedProduct) {
  const glm::dquat q = bvh_detail::quat_from_euler({glm::radians(30.0), glm::radians(-50.0), glm::radians(70.0)},
                                                   *bvh_detail::parse_axis_order("YXZ"));
  EXPECT_LT(max_difference(glm::mat3_cast(q), rot_y(30) * rot_x(-50) * rot_z(70)), 1e-12);
}

// ---------------------------------------------------------------------------------------------
// Write -> read round trips

struct RoundTripCase {
  const char* file;
  const char* order;
};
void PrintTo(const RoundTripCase& c, std::ostream* os) { *os << c.file << " " << c.order; }

class BvhRoundTrip : public ::testing::TestWithParam<RoundTripCase> {};

TEST_P(BvhRoundTrip, WorldPositionsFramesAndDurationSurvive) {
  const RoundTripCase param = GetParam();
  const Character original = load(data_path(param.file));
  TempDir dir;
  const std::string out = dir.file("out.bvh");
  BvhWriteOptions options;
  options.rotation_order = param.order;
  const DenseClip dense = sample_dense(original.skeleton, original.clips[0]);
  const Status status = write_bvh(original.skeleton, dense, out, options);
  ASSERT_TRUE(status.ok()) << status.error().what();
  const Character back = load(out);
  EXPECT_TRUE(back.notes.empty());
  ASSERT_EQ(back.skeleton.names, original.skeleton.names);
  EXPECT_EQ(back.skeleton.parents, original.skeleton.parents);
  EXPECT_EQ(back.skeleton.end_site, original.skeleton.end_site);
  EXPECT_EQ(back.clips[0].frame_times.size(), original.clips[0].frame_times.size());
  EXPECT_NEAR(back.clips[0].duration, original.clips[0].duration, 1e-5f * original.clips[0].duration);
  const float height = rest_height(original.skeleton);
  EXPECT_POSITIONS_NEAR(world_positions(back), world_positions(original), 1e-6f, height);
  // The channel lines use the requested order.
  const std::string text = read_all(out);
  std::string listed;
  for (const char* p = param.order; *p; ++p) listed += std::string(" ") + *p + "rotation";
  EXPECT_NE(text.find("Zposition" + listed + "\n"), std::string::npos);
}

INSTANTIATE_TEST_SUITE_P(
    BundledBvhFiles, BvhRoundTrip,
    ::testing::Values(RoundTripCase{"cmu_01_01.bvh", "ZYX"}, RoundTripCase{"cmu_01_01.bvh", "XYZ"},
                      RoundTripCase{"cmu_01_01.bvh", "YXZ"}, RoundTripCase{"cesiumman_walk.bvh", "ZYX"},
                      RoundTripCase{"cesiumman_walk.bvh", "XYZ"}, RoundTripCase{"cesiumman_walk.bvh", "YXZ"},
                      RoundTripCase{"fox_run.bvh", "ZYX"}, RoundTripCase{"fox_run.bvh", "XYZ"},
                      RoundTripCase{"fox_run.bvh", "YXZ"}),
    [](const ::testing::TestParamInfo<RoundTripCase>& info) {
      std::string name = fs::path(info.param.file).stem().string() + "_" + info.param.order;
      return name;
    });

int count_of(const std::string& text, const std::string& what) {
  int n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + 1)) ++n;
  return n;
}

TEST(BvhWrite, PositionChannelOptions) {
  const Character c = load(data_path("cesiumman_walk.bvh"));
  const DenseClip dense = sample_dense(c.skeleton, c.clips[0]);
  TempDir dir;
  const auto channel_lines = [&](BvhWriteOptions::Positions positions) {
    BvhWriteOptions options;
    options.positions = positions;
    const std::string out = dir.file("p.bvh");
    EXPECT_TRUE(write_bvh(c.skeleton, dense, out, options).ok());
    const std::string text = read_all(out);
    return std::pair(count_of(text, "CHANNELS 6 "), count_of(text, "CHANNELS 3 "));
  };
  EXPECT_EQ(channel_lines(BvhWriteOptions::Positions::kRoot), std::pair(1, 18));
  EXPECT_EQ(channel_lines(BvhWriteOptions::Positions::kAll), std::pair(19, 0));
  // CesiumMan's walk moves a few joints' translations (its file keys all of them).
  const auto [animated, rotation_only] = channel_lines(BvhWriteOptions::Positions::kAnimated);
  EXPECT_GE(animated, 1);
  EXPECT_EQ(animated + rotation_only, 19);

  // kAll round-trips as well as the default.
  BvhWriteOptions all;
  all.positions = BvhWriteOptions::Positions::kAll;
  const std::string out = dir.file("all.bvh");
  ASSERT_TRUE(write_bvh(c.skeleton, dense, out, all).ok());
  EXPECT_POSITIONS_NEAR(world_positions(load(out)), world_positions(c), 1e-6f, rest_height(c.skeleton));
}

TEST(BvhWrite, RootAbsorbsAncestorRotationAndUniformScale) {
  Character c = load(data_path("cesiumman_walk.bvh"));
  const float height = 0.01f * rest_height(c.skeleton);
  // As a glTF file would have it: a 0.01 scale and a Z-up rotation above the root.
  const glm::mat4 ancestor = glm::translate(glm::mat4(1.0f), glm::vec3(0.1f, 0.2f, -0.3f)) *
                             glm::rotate(glm::mat4(1.0f), glm::radians(-90.0f), glm::vec3(1, 0, 0)) *
                             glm::scale(glm::mat4(1.0f), glm::vec3(0.01f));
  c.skeleton.ancestor_world = ancestor;
  for (int j = 0; j < c.skeleton.joint_count(); ++j) {
    c.skeleton.bind_world[j] = ancestor * c.skeleton.bind_world[j];
    c.skeleton.offset[j] = glm::inverse(c.skeleton.bind_world[j]);
  }
  const DenseClip dense = sample_dense(c.skeleton, c.clips[0]);
  TempDir dir;
  const std::string out = dir.file("scaled.bvh");
  const Status status = write_bvh(c.skeleton, dense, out);
  ASSERT_TRUE(status.ok()) << status.error().what();
  const Character back = load(out);
  EXPECT_POSITIONS_NEAR(world_positions(back), world_positions(c), 1e-6f, height);

  // A non-uniform scale cannot go into a BVH root.
  Skeleton stretched = c.skeleton;
  stretched.ancestor_world = glm::scale(glm::mat4(1.0f), glm::vec3(1.0f, 2.0f, 1.0f));
  DenseClip stretched_dense = dense;
  stretched_dense.ancestor_world.assign(dense.frames, stretched.ancestor_world);
  const std::string bad = dir.file("stretched.bvh");
  const Status refused = write_bvh(stretched, stretched_dense, bad);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(std::string(refused.error().what()).find(bad), std::string::npos);
  EXPECT_FALSE(fs::exists(bad));
}

TEST(BvhWrite, LeafJointsGetAnEndSiteAlongTheirBone) {
  TempDir dir;
  const std::string in = dir.file("small.bvh");
  write_all(in, kSmall);
  const Character c = load(in);
  const std::string out = dir.file("small_out.bvh");
  ASSERT_TRUE(write_bvh(c.skeleton, sample_dense(c.skeleton, c.clips[0]), out).ok());
  const Character back = load(out);
  // "Root Bone" becomes "Root_Bone"; the leaf "Arm_end" (OFFSET 4 0 0) gets an End Site at 1/4.
  ASSERT_EQ(back.skeleton.joint_count(), 5);
  EXPECT_EQ(back.skeleton.names[0], "Root_Bone");
  EXPECT_EQ(back.skeleton.names[3], "Arm_end");
  EXPECT_EQ(back.skeleton.end_site[4], 1);
  EXPECT_EQ(back.skeleton.parents[4], 3);
  const glm::vec3 tip = back.skeleton.rest_local[4].translation;
  EXPECT_NEAR(glm::length(tip - glm::vec3(1, 0, 0)), 0.0f, 1e-6f);
  // Shared joints keep their world positions.
  const std::vector<glm::vec3> a = world_positions(c), b = world_positions(back);
  for (int f = 0; f < 2; ++f)
    for (int j = 0; j < 4; ++j) EXPECT_NEAR(glm::length(a[f * 4 + j] - b[f * 5 + j]), 0.0f, 1e-5f);
}

TEST(BvhWrite, EulerAnglesStayContinuousThroughFullTurns) {
  // The root spins about Y through two full turns: the written angle must not jump back by 360.
  std::string text = "HIERARCHY\nROOT R\n{\n OFFSET 0 0 0\n CHANNELS 3 Zrotation Yrotation Xrotation\n"
                     " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 73\nFrame Time: 0.1\n";
  for (int k = 0; k < 73; ++k) text += "0 " + std::to_string(k * 10) + " 0\n";
  TempDir dir;
  const std::string in = dir.file("spin.bvh"), out = dir.file("spin_out.bvh");
  write_all(in, text);
  const Character c = load(in);
  BvhWriteOptions options;
  options.rotation_order = "XYZ";  // so the spin is the middle (gimbal-prone) angle's neighbour
  ASSERT_TRUE(write_bvh(c.skeleton, sample_dense(c.skeleton, c.clips[0]), out, options).ok());
  const std::string written = read_all(out);
  double previous[6] = {0, 0, 0, 0, 0, 0};
  for (int f = 0; f < 73; ++f) {
    const std::vector<double> row = motion_row(written, f);
    ASSERT_EQ(row.size(), 6u);
    if (f > 0) {
      for (int i = 0; i < 6; ++i) EXPECT_LT(std::abs(row[i] - previous[i]), 30.0) << "frame " << f << " value " << i;
    }
    std::copy(row.begin(), row.end(), previous);
  }
  EXPECT_POSITIONS_NEAR(world_positions(load(out)), world_positions(c), 1e-6f, 1.0f);
}

TEST(BvhWrite, BadArgumentsAreErrors) {
  const Character c = load(data_path("fox_run.bvh"));
  const DenseClip dense = sample_dense(c.skeleton, c.clips[0]);
  TempDir dir;
  BvhWriteOptions options;
  options.rotation_order = "XXZ";
  const std::string out = dir.file("bad.bvh");
  Status s = write_bvh(c.skeleton, dense, out, options);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.error().what()).find(out), std::string::npos);
  DenseClip wrong = dense;
  wrong.joints -= 1;
  s = write_bvh(c.skeleton, wrong, out);
  EXPECT_FALSE(s.ok());
  EXPECT_FALSE(fs::exists(out));
}

TEST(BvhWrite, MissingFolderGivesErrorAndNoFile) {
  const Character c = load(data_path("fox_run.bvh"));
  TempDir dir;
  const std::string out = dir.file("no/such/folder/fox.bvh");
  const Status s = write_bvh(c.skeleton, sample_dense(c.skeleton, c.clips[0]), out);
  ASSERT_FALSE(s.ok());
  EXPECT_NE(std::string(s.error().what()).find(out), std::string::npos);
  EXPECT_FALSE(fs::exists(out));
  EXPECT_FALSE(fs::exists(dir.file("no")));
}

TEST(BvhWrite, SingleFrameUsesThirtyFps) {
  const Character c = load(data_path("fox_run.bvh"));
  const std::vector<float> one{0.5f};
  TempDir dir;
  const std::string out = dir.file("one.bvh");
  ASSERT_TRUE(write_bvh(c.skeleton, sample_dense(c.skeleton, c.clips[0], one), out).ok());
  const Character back = load(out);
  EXPECT_EQ(back.clips[0].frame_times.size(), 1u);
  EXPECT_NEAR(back.clips[0].duration, 1.0f / 30.0f, 1e-7f);
}

// ---------------------------------------------------------------------------------------------
// Broken files

// Reads `text` written to `path`: either it loads, or the error names the file. Returns the result.
Result<Character> read_broken(const std::string& path, const std::string& text) {
  write_all(path, text);
  Result<Character> r = read_bvh(path);
  if (!r.ok()) {
    EXPECT_NE(std::string(r.error().what()).find(path), std::string::npos) << r.error().what();
  }
  return r;
}

std::string replace_first(std::string text, const std::string& what, const std::string& with) {
  const size_t at = text.find(what);
  EXPECT_NE(at, std::string::npos) << what;
  if (at != std::string::npos) text.replace(at, what.size(), with);
  return text;
}

// Expects an error whose message names the file and contains `needle`.
void expect_error(const std::string& path, const std::string& text, const std::string& needle) {
  const Result<Character> r = read_broken(path, text);
  ASSERT_FALSE(r.ok()) << "loaded, expected an error containing '" << needle << "'";
  EXPECT_NE(std::string(r.error().what()).find(needle), std::string::npos) << r.error().what();
}

TEST(BvhBroken, TruncatedAtManyOffsetsNeverCrashes) {
  const std::string good = read_all(data_path("cmu_01_01.bvh"));
  const size_t motion = good.find("MOTION");
  TempDir dir;
  const std::string path = dir.file("cut.bvh");
  std::vector<size_t> cuts{0, 1, 5, 9, 10, 20, 100, 500, 1000, motion - 1, motion, motion + 3, motion + 10,
                           motion + 40, good.size() / 2, good.size() - 200, good.size() - 1};
  for (size_t cut = 7; cut < motion; cut += 173) cuts.push_back(cut);
  for (size_t cut : cuts) {
    const Result<Character> r = read_broken(path, good.substr(0, cut));
    // Anything cut inside the hierarchy is missing its MOTION section.
    if (cut < motion + 20) {
      EXPECT_FALSE(r.ok()) << "cut at " << cut;
    }
  }
}

TEST(BvhBroken, BadNumbers) {
  const std::string good = read_all(data_path("cmu_01_01.bvh"));
  TempDir dir;
  const std::string path = dir.file("numbers.bvh");
  for (const char* bad : {"nan", "1e999", "abc", "-inf", "1.5x", "0x10"}) {
    // In an OFFSET (line 12) and in a motion row.
    expect_error(path, replace_first(good, "1.36306", bad), "line 12");
    expect_error(path, replace_first(good, "17.8693", bad), "frame 0");
  }
  expect_error(path, replace_first(good, "Frame Time: .0083333", "Frame Time: 0"), "Frame Time");
  expect_error(path, replace_first(good, "Frame Time: .0083333", "Frame Time: -1"), "Frame Time");
  expect_error(path, replace_first(good, "Frame Time: .0083333", "Frame Time: inf"), "Frame Time");
  expect_error(path, replace_first(good, "Frames: 2752", "Frames: -5"), "negative");
  expect_error(path, replace_first(good, "Frames: 2752", "Frames: 99999999999"), "frame count");
  expect_error(path, replace_first(good, "Frames: 2752", "Frames: many"), "Frames");
}

TEST(BvhBroken, StructureErrors) {
  const std::string good = read_all(data_path("cmu_01_01.bvh"));
  TempDir dir;
  const std::string path = dir.file("structure.bvh");
  // The first closing brace (LeftToeBase's End Site) removed: MOTION arrives inside a joint.
  expect_error(path, replace_first(good, "\t\t\t\t\t\t}", ""), "missing '}'");
  expect_error(path, replace_first(good, "JOINT LeftLeg", "JOINT LeftUpLeg"), "duplicate joint name 'LeftUpLeg'");
  expect_error(path, replace_first(good, "HIERARCHY", "HIERARCHIE"), "HIERARCHY");
  expect_error(path, good.substr(0, good.find("MOTION")), "MOTION");
  expect_error(path, replace_first(good, "JOINT LHipJoint", "BONE LHipJoint"), "unknown keyword 'BONE'");
  expect_error(path, replace_first(good, "CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 3 Zrotation Yrotation Wrotation"),
               "unknown channel 'Wrotation'");
  expect_error(path, replace_first(good, "CHANNELS 3 Zrotation Yrotation Xrotation", "CHANNELS 3 Zrotation Yrotation Zrotation"),
               "listed twice");
  expect_error(path, replace_first(good, "CHANNELS 3 Zrotation", "CHANNELS 7 Zrotation"), "count 7");
  expect_error(path, replace_first(good, "OFFSET 0 0 0", ""), "no OFFSET");
  expect_error(path, replace_first(good, "MOTION", "}\nMOTION"), "unbalanced");
  expect_error(path, "HIERARCHY\nMOTION\nFrames: 0\nFrame Time: 0.1\n", "no joints");
  expect_error(path, "", "empty");
  expect_error(path, std::string("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n End Site\n {\n  OFFSET 0 1 0\n  CHANNELS 0\n }\n}\n"),
               "End Site of 'A' cannot have CHANNELS");
  expect_error(path, std::string("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n}\nROOT B\n{\n OFFSET 0 0 0\n}\nMOTION\n"), "second ROOT");
  expect_error(path, std::string(1000, '\0'), "HIERARCHY");
  // Deep nesting must not exhaust the stack: refused by the depth limit (LoadLimits::max_depth), and
  // with the depth and joint limits lifted, parsed to the end without recursion.
  std::string deep = "HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\n";
  for (int k = 1; k < 200000; ++k) deep += "JOINT J" + std::to_string(k) + "\n{\nOFFSET 0 1 0\n";
  expect_error(path, deep, "LoadLimits::max_depth");
  const io::LoadOptions saved = io::default_load_options();
  io::default_load_options().limits.max_depth = io::default_load_options().limits.max_joints = 1'000'000;
  expect_error(path, deep, "missing '}'");
  io::default_load_options() = saved;
}

TEST(BvhBroken, RowsAndFrameCounts) {
  const std::string good = read_all(data_path("cmu_01_01.bvh"));
  TempDir dir;
  const std::string path = dir.file("rows.bvh");
  // The declared count disagrees with the rows: the rows win, with a note.
  for (const char* declared : {"Frames: 5", "Frames: 99999"}) {
    const Result<Character> r = read_broken(path, replace_first(good, "Frames: 2752", declared));
    ASSERT_TRUE(r.ok()) << r.error().what();
    EXPECT_EQ(r.value().clips[0].frame_times.size(), 2752u);
    ASSERT_EQ(r.value().notes.size(), 1u);
    EXPECT_NE(r.value().notes[0].find("2752"), std::string::npos) << r.value().notes[0];
  }
  // Fewer rows than declared (cut at a row boundary).
  const size_t row_end = good.find('\n', good.size() / 2);
  const Result<Character> cut = read_broken(path, good.substr(0, row_end + 1));
  ASSERT_TRUE(cut.ok()) << cut.error().what();
  EXPECT_LT(cut.value().clips[0].frame_times.size(), 2752u);
  EXPECT_EQ(cut.value().notes.size(), 1u);
  // The last row loses its last value: an error naming the frame.
  std::string short_last = good;
  while (!short_last.empty() && std::isspace(static_cast<unsigned char>(short_last.back()))) short_last.pop_back();
  short_last.erase(short_last.find_last_of(' '));
  expect_error(path, short_last + "\n", "frame 2751: expected 96 values, found 95");
  // A middle row with one value too many or too few.
  const size_t row3 = good.find('\n', good.find("Frame Time:"));
  std::string extra = good;
  extra.insert(good.find('\n', row3 + 1), " 0");
  expect_error(path, extra, "frame 0: expected 96 values, found 97");
}

TEST(BvhBroken, MutatedTokensNeverCrash) {
  // Every token of a small file replaced in turn by something hostile: loads or errors, never more.
  TempDir dir;
  const std::string path = dir.file("mutated.bvh");
  const std::string good = kSmall;
  std::vector<size_t> starts;
  for (size_t i = 0; i < good.size(); ++i)
    if (!std::isspace(static_cast<unsigned char>(good[i])) && (i == 0 || std::isspace(static_cast<unsigned char>(good[i - 1]))))
      starts.push_back(i);
  for (size_t start : starts) {
    const size_t end = std::min(good.find_first_of(" \t\n", start), good.size());
    for (const char* with : {"", "}", "{", "nan", "-1", "JOINT", "End", "999999999"}) {
      std::string text = good;
      text.replace(start, end - start, with);
      read_broken(path, text);
    }
  }
}

}  // namespace
}  // namespace chainshift::io
