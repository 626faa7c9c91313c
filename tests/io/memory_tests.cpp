// Loading from bytes in memory (every format) and building a Skeleton from a host engine's arrays.
#include <gtest/gtest.h>

#include <filesystem>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

using testing::data_path;

void expect_same_character(const Character& a, const Character& b) {
  ASSERT_EQ(a.skeleton.names, b.skeleton.names);
  EXPECT_EQ(a.skeleton.parents, b.skeleton.parents);
  ASSERT_EQ(a.clips.size(), b.clips.size());
  for (size_t i = 0; i < a.clips.size(); ++i) {
    EXPECT_EQ(a.clips[i].name, b.clips[i].name);
    EXPECT_EQ(a.clips[i].frame_times, b.clips[i].frame_times);
  }
  for (int j = 0; j < a.skeleton.joint_count(); ++j) EXPECT_EQ(a.skeleton.bind_world[j], b.skeleton.bind_world[j]);
}

struct MemoryCase {
  const char* file;
  io::FileKind kind;
};

class LoadFromMemory : public ::testing::TestWithParam<MemoryCase> {};

TEST_P(LoadFromMemory, GivesWhatThePathVersionGives) {
  const std::string path = data_path(GetParam().file);
  const Character from_file = io::load_character(path).take();
  const std::string bytes = testing::read_all(path);
  // The name stands for the file (a BVH's clip is named after its stem).
  const std::string name = std::filesystem::path(path).filename().string();
  const Character from_memory = io::load_character(bytes, GetParam().kind, name).take();
  EXPECT_EQ(from_memory.path, name);
  expect_same_character(from_memory, from_file);
}

INSTANTIATE_TEST_SUITE_P(Formats, LoadFromMemory,
                         ::testing::Values(MemoryCase{"Fox.glb", io::FileKind::kGlb}, MemoryCase{"fox_run.bvh", io::FileKind::kBvh},
                                           MemoryCase{"fbx/fox_m.fbx", io::FileKind::kFbx},
                                           MemoryCase{"fbx/kaykit_movement_cm_z_ascii.fbx", io::FileKind::kFbx}),
                         [](const ::testing::TestParamInfo<MemoryCase>& info) {
                           std::string name = info.param.file;
                           for (char& c : name)
                             if (!std::isalnum(static_cast<unsigned char>(c))) c = '_';
                           return name;
                         });

TEST(LoadFromMemory, GltfWithExternalFilesThroughAResolver) {
  const std::string folder = data_path("cesiumman");
  const std::string text = testing::read_all(folder + "/CesiumMan.gltf");
  std::vector<std::string> asked;
  const io::UriResolver resolver = [&](const std::string& uri) -> Result<std::string> {
    asked.push_back(uri);
    if (!std::filesystem::exists(folder + "/" + uri)) return Error("not in the host's archive");
    return testing::read_all(folder + "/" + uri);
  };
  const Character c = io::load_character(text, io::FileKind::kGltf, "CesiumMan.gltf", io::default_load_options(), resolver).take();
  expect_same_character(c, io::load_character(folder + "/CesiumMan.gltf").take());
  EXPECT_NE(std::find(asked.begin(), asked.end(), "CesiumMan_data.bin"), asked.end());
  // A character read from memory writes back with its meshes and images, like one read from a file.
  testing::TempDir dir;
  ASSERT_TRUE(io::write_gltf(c, {}, dir.file("out.glb")).ok());
  EXPECT_GT(std::filesystem::file_size(dir.file("out.glb")), 400'000u);

  // Without a resolver, an external URI is an error naming it.
  const auto no_resolver = io::load_character(text, io::FileKind::kGltf, "CesiumMan.gltf");
  ASSERT_FALSE(no_resolver.ok());
  EXPECT_NE(std::string(no_resolver.error().what()).find("CesiumMan.gltf: buffer 0: uri 'CesiumMan_data.bin' names an external file"),
            std::string::npos)
      << no_resolver.error().what();
  // A resolver's error is reported with the URI.
  const io::UriResolver refusing = [](const std::string&) -> Result<std::string> { return Error("archive closed"); };
  const auto refused = io::load_character(text, io::FileKind::kGltf, "CesiumMan.gltf", io::default_load_options(), refusing);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(std::string(refused.error().what()).find("archive closed"), std::string::npos) << refused.error().what();
  // Limits apply to the bytes given.
  io::LoadOptions small;
  small.limits.max_file_bytes = 100;
  const auto big = io::load_character(text, io::FileKind::kGltf, "CesiumMan.gltf", small, resolver);
  ASSERT_FALSE(big.ok());
  EXPECT_NE(std::string(big.error().what()).find("LoadLimits::max_file_bytes"), std::string::npos);
}

TEST(LoadFromMemory, BadBytesGiveTheFormatsErrors) {
  auto r = io::load_character(std::string("glTF\x02\0\0\0", 8), io::FileKind::kGlb, "x.glb");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(std::string(r.error().what()).rfind("x.glb: GLB header", 0), 0u) << r.error().what();
  r = io::load_character("HIERARCHY\nROOT", io::FileKind::kBvh, "x.bvh");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(std::string(r.error().what()).rfind("x.bvh: ", 0), 0u);
  r = io::load_character("not fbx", io::FileKind::kFbx, "x.fbx");
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(std::string(r.error().what()).rfind("x.fbx: not an FBX file", 0), 0u) << r.error().what();
  EXPECT_EQ(io::file_kind_from_name("a/B.FBX"), io::FileKind::kFbx);
  EXPECT_EQ(io::file_kind_from_name("a.glb"), io::FileKind::kGlb);
  EXPECT_FALSE(io::file_kind_from_name("a.obj").has_value());
}

// ---- skeleton_from_arrays ----

struct HostRig {
  std::vector<std::string> names{"hips", "spine", "head", "leg.l", "leg.r"};
  std::vector<int> parents{-1, 0, 1, 0, 0};
  std::vector<Transform> rest;
  HostRig() {
    rest.resize(names.size());
    rest[1].translation = {0, 0.2f, 0};
    rest[2].translation = {0, 0.3f, 0};
    rest[3].translation = {0.1f, -0.1f, 0};
    rest[4].translation = {-0.1f, -0.1f, 0};
    rest[0].translation = {0, 1, 0};
  }
  io::SkeletonArrays arrays() const {
    io::SkeletonArrays a;
    a.names = names;
    a.parents = parents;
    a.rest_local = rest;
    return a;
  }
};

std::string error_of(const Result<io::SkeletonFromArrays>& r) { return r.ok() ? "(no error)" : r.error().what(); }

TEST(SkeletonFromArrays, BuildsFromTrsOrMatricesInOneCall) {
  const HostRig h;
  const io::SkeletonFromArrays built = io::skeleton_from_arrays(h.arrays()).take();
  const Skeleton& s = built.skeleton;
  EXPECT_EQ(s.names, h.names);
  EXPECT_EQ(built.joint_of_input, (std::vector<int>{0, 1, 2, 3, 4}));
  testing::expect_vec3_near(glm::vec3(s.bind_world[2][3]), {0, 1.5f, 0}, 1e-6f);
  EXPECT_NEAR(rest_height(s), 0.6f, 1e-6f);
  std::vector<glm::mat4> matrices;
  for (const Transform& t : h.rest) matrices.push_back(t.matrix());
  io::SkeletonArrays a = h.arrays();
  a.rest_local = {};
  a.rest_local_matrices = matrices;
  const Skeleton m = io::skeleton_from_arrays(a).take().skeleton;
  for (int j = 0; j < 5; ++j) testing::expect_mat4_near(m.bind_world[j], s.bind_world[j], 1e-6f);
  // With inverse bind matrices the rest (bind) pose comes from them; the given pose is the node pose.
  std::vector<glm::mat4> ibm;
  for (int j = 0; j < 5; ++j) ibm.push_back(glm::inverse(glm::translate(s.bind_world[j], glm::vec3(0, 0, 0.5f))));
  a = h.arrays();
  a.inverse_bind = ibm;
  const Skeleton b = io::skeleton_from_arrays(a).take().skeleton;
  testing::expect_vec3_near(glm::vec3(b.bind_world[2][3]), {0, 1.5f, 0.5f}, 1e-5f);
  testing::expect_vec3_near(b.node_local[2].translation, {0, 0.3f, 0}, 1e-6f);
}

TEST(SkeletonFromArrays, ReordersParentsAfterChildrenAndSaysWhere) {
  HostRig h;
  // Input order: head, spine, hips, leg.l, leg.r (children before parents).
  h.names = {"head", "spine", "hips", "leg.l", "leg.r"};
  h.parents = {1, 2, -1, 2, 2};
  std::swap(h.rest[0], h.rest[2]);
  const io::SkeletonFromArrays built = io::skeleton_from_arrays(h.arrays()).take();
  EXPECT_EQ(built.skeleton.names, (std::vector<std::string>{"hips", "spine", "head", "leg.l", "leg.r"}));
  EXPECT_EQ(built.joint_of_input, (std::vector<int>{2, 1, 0, 3, 4}));
  io::SkeletonArrays strict = h.arrays();
  strict.allow_reorder = false;
  EXPECT_NE(error_of(io::skeleton_from_arrays(strict)).find("joint 0 ('head'): its parent 1 ('spine') comes after it"), std::string::npos)
      << error_of(io::skeleton_from_arrays(strict));
}

TEST(SkeletonFromArrays, RefusesBadArraysWithClearErrors) {
  const auto expect_error = [](const HostRig& h, const std::string& text) {
    const std::string e = error_of(io::skeleton_from_arrays(h.arrays(), "engine rig"));
    EXPECT_NE(e.find(text), std::string::npos) << e;
    EXPECT_EQ(e.rfind("engine rig: ", 0), 0u) << e;
  };
  HostRig h;
  h.parents[2] = 7;
  expect_error(h, "joint 2 ('head'): parent index 7 out of range");
  h = {};
  h.parents[1] = 1;
  expect_error(h, "joint 1 ('spine'): is its own parent");
  h = {};
  h.parents[1] = 2;  // spine <-> head
  expect_error(h, "its parents form a cycle");
  h = {};
  h.parents[3] = -1;
  expect_error(h, "joint 3 ('leg.l'): a second root");
  h = {};
  h.parents = {1, 2, 0, 0, 0};
  expect_error(h, "no root");
  h = {};
  h.names[4] = "leg.l";
  expect_error(h, "joint 4 ('leg.l'): duplicate joint name");
  h = {};
  h.names[1] = "";
  expect_error(h, "joint 1 has an empty name");
  h = {};
  h.parents.pop_back();
  expect_error(h, "4 parent indices for 5 names");
  h = {};
  h.rest[2].rotation = glm::quat(0, 0, 0, 0);
  expect_error(h, "joint 2 ('head'): rest rotation is a zero quaternion");
  h = {};
  h.rest[3].translation.x = std::numeric_limits<float>::quiet_NaN();
  expect_error(h, "joint 3 ('leg.l'): rest transform is not finite");
  h = {};
  io::SkeletonArrays a = h.arrays();
  a.rest_local = {};
  EXPECT_NE(error_of(io::skeleton_from_arrays(a)).find("exactly one of them"), std::string::npos);
  std::vector<glm::mat4> m(5, glm::mat4(1.0f));
  m[1][0][3] = 1.0f;  // last row not 0 0 0 1
  a.rest_local_matrices = m;
  EXPECT_NE(error_of(io::skeleton_from_arrays(a)).find("joint 1 ('spine'): rest matrix is not affine"), std::string::npos);
  m[1] = glm::mat4(0.0f);
  m[1][3][3] = 1.0f;
  EXPECT_NE(error_of(io::skeleton_from_arrays(a)).find("joint 1 ('spine'): rest matrix is singular"), std::string::npos);
}

}  // namespace
}  // namespace chainshift
