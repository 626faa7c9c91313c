// Domain helpers shared by the test binaries.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "chainshift/clip.h"
#include "chainshift/skeleton.h"
#include "test_files.h"

namespace chainshift::testing {

inline std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

// World joint positions of every frame: out[frame][joint].
inline std::vector<std::vector<glm::vec3>> world_positions(const Skeleton& s, const DenseClip& d) {
  const std::vector<glm::mat4> w = world_transforms(s, d);
  std::vector<std::vector<glm::vec3>> out(d.frames, std::vector<glm::vec3>(d.joints));
  for (int f = 0; f < d.frames; ++f)
    for (int j = 0; j < d.joints; ++j) out[f][j] = glm::vec3(w[static_cast<size_t>(f) * d.joints + j][3]);
  return out;
}

// Largest distance between matching joints of two position sets, over the listed joint pairs.
inline float max_distance(const std::vector<glm::vec3>& a, const std::vector<glm::vec3>& b,
                          const std::vector<std::pair<int, int>>& pairs, float scale_b = 1.0f) {
  float worst = 0.0f;
  for (auto [i, k] : pairs) worst = std::max(worst, glm::length(a[i] - b[k] * scale_b));
  return worst;
}

// Pairs of joint indices with the same name (End Sites left out).
inline std::vector<std::pair<int, int>> joints_by_name(const Skeleton& a, const Skeleton& b) {
  std::vector<std::pair<int, int>> pairs;
  for (int i = 0; i < a.joint_count(); ++i) {
    if (a.end_site[i]) continue;
    const int k = b.find(a.names[i]);
    if (k >= 0 && !b.end_site[k]) pairs.emplace_back(i, k);
  }
  return pairs;
}

// Every joint position of `a` within tol_of_height x height of `b`'s, frame by frame.
#define EXPECT_POSES_NEAR(a, b, pairs, height, tol_of_height)                                    \
  do {                                                                                            \
    ASSERT_EQ((a).size(), (b).size());                                                            \
    for (size_t f_ = 0; f_ < (a).size(); ++f_) {                                                  \
      const float d_ = ::chainshift::testing::max_distance((a)[f_], (b)[f_], (pairs));            \
      EXPECT_LE(d_, (tol_of_height) * (height)) << "frame " << f_ << ": " << d_ / (height) << " of height"; \
    }                                                                                             \
  } while (0)

inline void expect_vec3_near(const glm::vec3& a, const glm::vec3& b, float tol) {
  EXPECT_NEAR(a.x, b.x, tol);
  EXPECT_NEAR(a.y, b.y, tol);
  EXPECT_NEAR(a.z, b.z, tol);
}

inline void expect_mat4_near(const glm::mat4& a, const glm::mat4& b, float tol) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) EXPECT_NEAR(a[c][r], b[c][r], tol) << "column " << c << " row " << r;
}

// Every bundled character file of tests/data, with the skinned file of the same rig for a clip-only one.
struct BundledFile {
  const char* file;
  const char* reference;  // or nullptr
};
inline constexpr BundledFile kBundledFiles[] = {
    {"cmu_01_01.bvh", nullptr},
    {"cesiumman_walk.bvh", nullptr},
    {"fox_run.bvh", nullptr},
    {"cesiumman/CesiumMan.gltf", nullptr},
    {"Fox.glb", nullptr},
    {"RobotExpressive.glb", nullptr},
    {"kaykit_mannequin/manny_med_mod.gltf", nullptr},
    {"KayKit_Rig_Medium_MovementBasic.glb", "kaykit_mannequin/manny_med_mod.gltf"},
    {"rigify_human.glb", nullptr},
    {"rigify_basic_human_tpose_cm.glb", nullptr},
};

}  // namespace chainshift::testing
