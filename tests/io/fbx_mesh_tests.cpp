// FBX meshes (issue 14): a character read from FBX keeps its meshes (io::read_meshes), so a glTF
// written for an FBX target carries them, skinned. Ground truth: the glTF files the FBX copies were
// made from (tests/data/fbx/manifest.json): the same surface in the bind pose, and the same skinned
// surface on a frame of the same clip.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../test_files.h"
#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using testing::data_path;

struct MeshCase {
  std::string fbx, gltf, clip, take;  // take: the FBX clip name ends with "|<action>"
};

std::vector<MeshCase> mesh_cases() {
  std::ifstream in(data_path("fbx/manifest.json"));
  const nlohmann::json doc = nlohmann::json::parse(in);
  std::vector<MeshCase> out;
  for (const auto& f : doc["files"]) {
    const std::string fbx = f["fbx"];
    // RobotExpressive's clusters hold a bind pose Blender did not take from the glTF (README, FBX:
    // up to 0.78 of height off at the right hand); the clip files have no mesh.
    if (fbx == "robot_m.fbx" || fbx.find("movement") != std::string::npos) continue;
    MeshCase c{fbx, f["source"], "", ""};
    if (!f["clips"].empty()) c.clip = f["clips"][0]["gltf_clip"], c.take = f["clips"][0]["action"];
    out.push_back(c);
  }
  return out;
}

std::vector<glm::vec3> all_positions(const io::CharacterMeshes& m) {
  std::vector<glm::vec3> out;
  for (const auto& p : m.primitives) out.insert(out.end(), p.positions.begin(), p.positions.end());
  return out;
}

// The skinning matrices of one frame: world_j * offset_j.
std::vector<glm::mat4> skinning(const Skeleton& s, const std::vector<glm::mat4>& world) {
  std::vector<glm::mat4> out(world.size());
  for (size_t j = 0; j < world.size(); ++j) out[j] = world[j] * s.offset[j];
  return out;
}

// Skinned positions of every vertex for skinning matrices `deform` (one frame).
std::vector<glm::vec3> skinned(const io::CharacterMeshes& m, const std::vector<glm::mat4>& deform) {
  std::vector<glm::vec3> out;
  for (const auto& p : m.primitives)
    for (size_t v = 0; v < p.positions.size(); ++v) {
      glm::vec4 q(0.0f);
      for (int k = 0; k < 4; ++k)
        if (p.weights[v][k] > 0.0f) {
          const int j = static_cast<int>(p.joints[v][k]);
          q += p.weights[v][k] * (deform[static_cast<size_t>(j)] * glm::vec4(p.positions[v], 1.0f));
        }
      out.emplace_back(q);
    }
  return out;
}

size_t nearest(const std::vector<glm::vec3>& points, const glm::vec3& p) {
  size_t best = 0;
  float d = std::numeric_limits<float>::max();
  for (size_t i = 0; i < points.size(); ++i)
    if (const float e = glm::dot(points[i] - p, points[i] - p); e < d) d = e, best = i;
  return best;
}

class FbxMeshes : public ::testing::TestWithParam<MeshCase> {};

// Every FBX vertex lies on a vertex of the glTF original (bind pose, 1e-4 of height), is skinned like
// it, and the file has as many triangles. Skinned like it: deformed by the same skinning matrices (the
// glTF clip's on one frame, given to the FBX joints of the same name, so that the clips' own
// differences, the Wolf's head, do not count; Blender turns bone axes, so joint matrices would not
// do), each vertex lands where its glTF vertex does (1e-4 of height).
TEST_P(FbxMeshes, SurfaceAndSkinningEqualTheGltfOriginal) {
  const MeshCase& c = GetParam();
  const Character fbx = io::read_fbx(data_path("fbx/" + c.fbx)).take();
  const Character gltf = io::load_character(std::string(CHAINSHIFT_TEST_DATA_DIR) + "/../../" + c.gltf).take();
  const io::CharacterMeshes mf = io::read_meshes(fbx).take(), mg = io::read_meshes(gltf).take();
  ASSERT_FALSE(mf.primitives.empty()) << c.fbx;
  size_t tf = 0, tg = 0;
  for (const auto& p : mf.primitives) {
    tf += p.indices.size() / 3;
    ASSERT_EQ(p.normals.size(), p.positions.size());
    ASSERT_EQ(p.joints.size(), p.positions.size());
    for (const glm::vec4& w : p.weights) ASSERT_NEAR(w.x + w.y + w.z + w.w, 1.0f, 1e-5f);
    for (const glm::uvec4& j : p.joints)
      for (int k = 0; k < 4; ++k) ASSERT_LT(static_cast<int>(j[k]), fbx.skeleton.joint_count());
  }
  for (const auto& p : mg.primitives) tg += p.indices.size() / 3;
  EXPECT_EQ(tf, tg) << c.fbx;
  const float h = rest_height(gltf.skeleton);
  const std::vector<glm::vec3> pf = all_positions(mf), pg = all_positions(mg);
  std::vector<size_t> match(pf.size());
  float rest_worst = 0.0f;
  for (size_t v = 0; v < pf.size(); ++v) {
    match[v] = nearest(pg, pf[v]);
    rest_worst = std::max(rest_worst, glm::length(pg[match[v]] - pf[v]) / h);
  }
  float pose_worst = 0.0f;
  if (!c.clip.empty()) {
    int take = -1;
    for (size_t i = 0; i < fbx.clips.size(); ++i)
      if (fbx.clips[i].name.size() > c.take.size() && fbx.clips[i].name.substr(fbx.clips[i].name.size() - c.take.size()) == c.take)
        take = static_cast<int>(i);
    ASSERT_GE(take, 0) << c.take;
    const int original = gltf.find_clip(c.clip);
    ASSERT_GE(original, 0) << c.clip;
    const Clip& g = gltf.clips[static_cast<size_t>(original)];
    const float times[] = {0.5f * (g.start_time() + g.end_time())};
    const std::vector<glm::mat4> dg = skinning(gltf.skeleton, world_transforms(gltf.skeleton, sample_dense(gltf.skeleton, g, times)));
    std::vector<glm::mat4> df(static_cast<size_t>(fbx.skeleton.joint_count()), glm::mat4(1.0f));
    for (int j = 0; j < fbx.skeleton.joint_count(); ++j) {
      const int k = gltf.skeleton.find(fbx.skeleton.names[static_cast<size_t>(j)]);
      // A joint the glTF lacks (an end bone Blender added) deforms with its parent.
      df[static_cast<size_t>(j)] = k >= 0 ? dg[static_cast<size_t>(k)] : df[static_cast<size_t>(fbx.skeleton.parents[static_cast<size_t>(j)])];
    }
    const std::vector<glm::vec3> sf = skinned(mf, df);
    const std::vector<glm::vec3> sg = skinned(mg, dg);
    for (size_t v = 0; v < pf.size(); ++v) pose_worst = std::max(pose_worst, glm::length(sg[match[v]] - sf[v]) / h);
  }
  std::printf("%s: %zu vertices, %zu triangles; worst vertex off the glTF's %.2e of height at rest, %.2e skinned\n", c.fbx.c_str(),
              pf.size(), tf, rest_worst, pose_worst);
  EXPECT_LE(rest_worst, 1e-4f);
  EXPECT_LE(pose_worst, 1e-4f);
}

INSTANTIATE_TEST_SUITE_P(Files, FbxMeshes, ::testing::ValuesIn(mesh_cases()), [](const auto& info) {
  std::string n = info.param.fbx;
  for (char& ch : n)
    if (!std::isalnum(static_cast<unsigned char>(ch))) ch = '_';
  return n;
});

// A glTF written for an FBX target holds its meshes, skinned to the written skeleton: read back,
// the same vertices, triangles and weights, and the same skinned surface on a frame of its clip.
TEST(FbxMeshes, AGltfWrittenForAnFbxTargetCarriesItsSkinnedMeshes) {
  const Character fbx = io::read_fbx(data_path("fbx/cesiumman_m.fbx")).take();
  ASSERT_FALSE(fbx.clips.empty());
  std::random_device rd;
  const fs::path dir = fs::temp_directory_path() / ("chainshift_fbx_mesh_" + std::to_string(rd()));
  fs::create_directories(dir);
  const std::string out = (dir / "out.glb").string();
  Clip clip = fbx.clips[0];
  clip.name = "written";
  ASSERT_TRUE(io::write_gltf(fbx, std::span<const Clip>(&clip, 1), out).ok());
  const Character back = io::load_character(out).take();
  fs::remove_all(dir);
  const io::CharacterMeshes mf = io::read_meshes(fbx).take(), mb = io::read_meshes(back).take();
  ASSERT_EQ(mb.primitives.size(), mf.primitives.size());
  const float h = rest_height(fbx.skeleton);
  for (size_t i = 0; i < mf.primitives.size(); ++i) {
    ASSERT_EQ(mb.primitives[i].positions.size(), mf.primitives[i].positions.size());
    EXPECT_EQ(mb.primitives[i].indices, mf.primitives[i].indices);
    for (size_t v = 0; v < mf.primitives[i].positions.size(); ++v)
      ASSERT_LE(glm::length(mb.primitives[i].positions[v] - mf.primitives[i].positions[v]), 1e-6f * h);
  }
  const int k = back.find_clip("written");
  ASSERT_GE(k, 0);
  const float t = 0.5f * (clip.start_time() + clip.end_time());
  const float times[] = {t};
  const std::vector<glm::vec3> a = skinned(mf, skinning(fbx.skeleton, world_transforms(fbx.skeleton, sample_dense(fbx.skeleton, clip, times))));
  const std::vector<glm::vec3> b = skinned(
      mb, skinning(back.skeleton, world_transforms(back.skeleton, sample_dense(back.skeleton, back.clips[static_cast<size_t>(k)], times))));
  ASSERT_EQ(a.size(), b.size());
  float worst = 0.0f;
  for (size_t v = 0; v < a.size(); ++v) worst = std::max(worst, glm::length(a[v] - b[v]) / h);
  std::printf("written and read back: worst skinned vertex %.2e of height\n", worst);
  EXPECT_LE(worst, 1e-5f);
}

// Textures: CesiumMan's FBX carries its JPEG embedded (Blender's "embed textures", as Mixamo's "FBX
// with embedded media"): the primitive's base colour texture is the glTF original's image, byte for
// byte, and a glTF written for the FBX target carries it.
TEST(FbxTextures, AnEmbeddedTextureIsTheOriginalImage) {
  const Character fbx = io::read_fbx(data_path("fbx/cesiumman_m.fbx")).take();
  const io::CharacterMeshes m = io::read_meshes(fbx).take();
  const std::string jpeg = testing::read_all(data_path("cesiumman/CesiumMan_img0.jpg"));
  ASSERT_EQ(m.images.size(), 1u);
  EXPECT_EQ(m.images[0].mime_type, "image/jpeg");
  EXPECT_EQ(std::string(m.images[0].bytes.begin(), m.images[0].bytes.end()), jpeg);
  ASSERT_EQ(m.primitives.size(), 1u);
  EXPECT_EQ(m.primitives[0].texture, 0);
  testing::TempDir dir;
  const Clip clip = fbx.clips[0];
  ASSERT_TRUE(io::write_gltf(fbx, std::span<const Clip>(&clip, 1), dir.file("out.glb")).ok());
  const io::CharacterMeshes back = io::read_meshes(io::load_character(dir.file("out.glb")).take()).take();
  ASSERT_EQ(back.images.size(), 1u);
  EXPECT_EQ(std::string(back.images[0].bytes.begin(), back.images[0].bytes.end()), jpeg);
  EXPECT_EQ(back.primitives[0].texture, 0);
}

// An external texture is looked for in the model's folder: by its relative path while that stays
// inside, else by its file name (an FBX often keeps the absolute path of the machine it was made
// on); one outside the folder is not read (issue 15's confinement), unless outside files are
// allowed; a model read from memory reads none. The Fox's ASCII FBX, its texture path rewritten.
TEST(FbxTextures, ExternalTexturesAreReadFromTheModelsFolderOnly) {
  const std::string original = testing::read_all(data_path("fbx/fox_m_ascii.fbx"));
  const std::string png = testing::read_all(data_path("render/cesiumman_walk_0.5s_three_quarter.png"));
  ASSERT_GT(png.size(), 8u);
  auto with_texture_path = [&](const std::string& path) {
    std::string text = original;
    for (const char* key : {"RelativeFilename: \".\"", "Filename: \"/work/wt2/tests/data/fbx\""}) {
      for (size_t at = text.find(key); at != std::string::npos; at = text.find(key, at + 1)) {
        const std::string field = std::string(key).substr(0, std::string(key).find(':'));
        const std::string value = field + ": \"" + path + "\"";
        text.replace(at, std::strlen(key), value);
        at += value.size() - 1;
      }
    }
    return text;
  };
  testing::TempDir dir;
  fs::create_directories(dir.path / "model");
  auto write = [&](const fs::path& p, const std::string& bytes) {
    std::ofstream(p, std::ios::binary).write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  };
  write(dir.path / "model" / "fur.png", png);
  write(dir.path / "secret.png", png);
  auto images = [&](const std::string& texture_path, bool allow) {
    write(dir.path / "model" / "fox.fbx", with_texture_path(texture_path));
    io::LoadOptions options;
    options.allow_outside_uris = allow;
    const Character c = io::read_fbx((dir.path / "model" / "fox.fbx").string(), options).take();
    return io::read_meshes(c).take().images.size();
  };
  EXPECT_EQ(images("fur.png", false), 1u) << "relative, inside";
  EXPECT_EQ(images("C:\\\\Users\\\\artist\\\\fox\\\\fur.png", false), 1u) << "another machine's absolute path: by file name";
  EXPECT_EQ(images("../secret.png", false), 0u) << "outside the folder";
  EXPECT_EQ(images("../secret.png", true), 1u) << "outside, allowed";
  EXPECT_EQ(images("missing.png", false), 0u) << "no such file: the material's colour stands";
  const std::string bytes = with_texture_path("fur.png");
  const Character memory = io::load_character(bytes, io::FileKind::kFbx, "fox.fbx").take();
  EXPECT_EQ(io::read_meshes(memory).take().images.size(), 0u) << "from memory: no folder";
}

}  // namespace
}  // namespace chainshift
