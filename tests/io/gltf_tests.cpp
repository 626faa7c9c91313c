// glTF reader and writer on the bundled files: what each file contains, bind versus node pose, deform
// flags, round trips through .glb and .gltf, and the Khronos validator on everything we write.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;
using testing::data_path;
using testing::TempDir;
using testing::read_all;


// A glTF container opened without tinygltf, so the checks below do not share the reader's code:
// the JSON document and every buffer's bytes (GLB BIN chunk or external .bin).
struct RawGltf {
  fs::path folder;
  json doc;
  std::vector<std::string> buffers;
};

uint32_t le32(const std::string& b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

RawGltf open_raw(const std::string& path) {
  RawGltf raw;
  raw.folder = fs::path(path).parent_path();
  const std::string bytes = read_all(path);
  std::string bin;
  if (fs::path(path).extension() == ".glb") {
    EXPECT_GE(bytes.size(), 20u) << path;
    if (bytes.size() < 20) return raw;
    EXPECT_EQ(bytes.compare(0, 4, "glTF"), 0) << path;
    EXPECT_EQ(le32(bytes, 8), bytes.size()) << path;
    const uint32_t json_length = le32(bytes, 12);
    raw.doc = json::parse(bytes.substr(20, json_length));
    const size_t bin_at = 20 + static_cast<size_t>(json_length);
    if (bin_at + 8 <= bytes.size()) bin = bytes.substr(bin_at + 8, le32(bytes, bin_at));
  } else {
    raw.doc = json::parse(bytes);
  }
  for (const auto& b : raw.doc.value("buffers", json::array())) {
    if (!b.contains("uri")) {
      raw.buffers.push_back(bin);
    } else {
      const std::string uri = b["uri"];
      EXPECT_NE(uri.rfind("data:", 0), 0u) << "data URIs are not used by the test files";
      raw.buffers.push_back(read_all(raw.folder / uri));
    }
  }
  return raw;
}

// The encoded bytes of image i, from its bufferView or from the file its URI names.
std::string image_bytes(const RawGltf& raw, int i) {
  const json& image = raw.doc["images"][i];
  if (image.contains("bufferView")) {
    const json& view = raw.doc["bufferViews"][image["bufferView"].get<int>()];
    return raw.buffers[view["buffer"].get<int>()].substr(view.value("byteOffset", 0), view["byteLength"].get<size_t>());
  }
  const std::string uri = image["uri"];
  EXPECT_TRUE(fs::is_regular_file(raw.folder / uri)) << (raw.folder / uri);
  return read_all(raw.folder / uri);
}

// Accessor elements as floats (enough of the spec for JOINTS_n and WEIGHTS_n).
std::vector<float> accessor_values(const RawGltf& raw, int index) {
  const json& a = raw.doc["accessors"][index];
  const json& view = raw.doc["bufferViews"][a["bufferView"].get<int>()];
  const std::string& buffer = raw.buffers[view["buffer"].get<int>()];
  const int type = a["componentType"];
  const int size = type == 5121 ? 1 : type == 5123 ? 2 : 4;
  const std::string kind = a["type"];
  const int components = kind == "SCALAR" ? 1 : kind == "VEC2" ? 2 : kind == "VEC3" ? 3 : kind == "VEC4" ? 4 : 16;
  const size_t stride = view.value("byteStride", static_cast<size_t>(size * components));
  const size_t base = view.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0});
  std::vector<float> out;
  for (size_t e = 0; e < a["count"].get<size_t>(); ++e)
    for (int c = 0; c < components; ++c) {
      const char* p = buffer.data() + base + e * stride + static_cast<size_t>(c) * size;
      if (type == 5126) {
        float f;
        std::memcpy(&f, p, 4);
        out.push_back(f);
      } else if (type == 5121) {
        out.push_back(static_cast<float>(static_cast<unsigned char>(*p)));
      } else {
        uint16_t q;
        std::memcpy(&q, p, 2);
        out.push_back(static_cast<float>(q));
      }
    }
  return out;
}

struct ExpectedFile {
  std::string file;
  int joints;
  std::string root;
  float height;
  std::vector<std::pair<std::string, float>> clips;  // name, duration in seconds
  bool mesh_space_ibm;
};

// From tests/data/README.md and the shared data folder's full listing it points to.
const std::vector<ExpectedFile>& expected_files() {
  static const std::vector<ExpectedFile> files = {
      {"Fox.glb", 24, "_rootJoint", 60.73f, {{"Survey", 3.4167f}, {"Walk", 0.7083f}, {"Run", 1.1583f}}, false},
      {"KayKit_Rig_Medium_MovementBasic.glb",
       23,
       "root",
       1.241f,
       {{"Rig_Medium|Jump_Full_Long", 2.3667f},
        {"Rig_Medium|Jump_Full_Short", 1.2f},
        {"Rig_Medium|Jump_Idle", 1.1f},
        {"Rig_Medium|Jump_Land", 0.7f},
        {"Rig_Medium|Jump_Start", 0.6333f},
        {"Rig_Medium|Running_A", 0.8333f},
        {"Rig_Medium|Running_B", 0.8333f},
        {"Rig_Medium|T-Pose", 0.0667f},
        {"Rig_Medium|Walking_A", 1.1f},
        {"Rig_Medium|Walking_B", 1.1f},
        {"Rig_Medium|Walking_C", 1.6333f}},
       false},
      {"RobotExpressive.glb",
       43,
       "Bone",
       3.044f,
       {{"Dance", 3.3333f},
        {"Death", 0.9583f},
        {"Idle", 3.3333f},
        {"Jump", 0.7083f},
        {"No", 1.6667f},
        {"Punch", 0.8333f},
        {"Running", 0.9583f},
        {"Sitting", 0.4167f},
        {"Standing", 0.4167f},
        {"ThumbsUp", 1.5833f},
        {"Walking", 0.9583f},
        {"WalkJump", 0.8333f},
        {"Wave", 1.8333f},
        {"Yes", 1.6667f}},
       true},
      {"cesiumman/CesiumMan.gltf", 19, "Skeleton_torso_joint_1", 1.169f, {{"animation_0", 2.0f}}, true},
      {"kaykit_mannequin/manny_med_mod.gltf", 21, "root", 1.241f, {}, false},
      {"rigify_human.glb", 67, "spine", 1.781f, {{"Animation", 2.0f}}, false},
      // The README's listing calls these IBMs world space, but read that way the joints land 100x
      // too far out (178 units tall against the 1.78 m node pose): they are centimetre matrices
      // relative to the skinned mesh node, which hangs under the UnitScale_0.01 node.
      {"rigify_basic_human_tpose_cm.glb", 29, "spine", 1.781f, {{"Animation", 2.0f}}, true},
  };
  return files;
}

Character load(const std::string& path) {
  Result<Character> r = io::read_gltf(path);
  if (!r.ok()) ADD_FAILURE() << r.error().what();
  return std::move(r).take();
}

bool has_note(const Character& c, const std::string& text) {
  return std::any_of(c.notes.begin(), c.notes.end(), [&](const std::string& n) { return n.find(text) != std::string::npos; });
}

float max_abs_difference(const glm::mat4& a, const glm::mat4& b, int columns = 4) {
  float worst = 0.0f;
  for (int c = 0; c < columns; ++c)
    for (int r = 0; r < 4; ++r) worst = std::max(worst, std::abs(a[c][r] - b[c][r]));
  return worst;
}

// Degrees below horizontal of the bone from joint a to joint b (negative: above).
float degrees_below_horizontal(const glm::mat4& a, const glm::mat4& b) {
  const glm::vec3 d = glm::normalize(glm::vec3(b[3]) - glm::vec3(a[3]));
  return glm::degrees(std::asin(std::clamp(-d.y, -1.0f, 1.0f)));
}

TEST(GltfRead, EveryFileMatchesTheDataReadme) {
  for (const ExpectedFile& e : expected_files()) {
    SCOPED_TRACE(e.file);
    const Character c = load(data_path(e.file));
    EXPECT_EQ(c.path, data_path(e.file));
    EXPECT_EQ(c.format, FileFormat::kGltf);
    EXPECT_EQ(c.skeleton.joint_count(), e.joints);
    ASSERT_FALSE(c.skeleton.names.empty());
    EXPECT_EQ(c.skeleton.names[0], e.root);
    EXPECT_EQ(c.skeleton.parents[0], -1);
    ASSERT_EQ(c.clips.size(), e.clips.size());
    for (size_t k = 0; k < e.clips.size(); ++k) {
      EXPECT_EQ(c.clips[k].name, e.clips[k].first);
      EXPECT_NEAR(c.clips[k].duration, e.clips[k].second, 1e-3f) << c.clips[k].name;
      EXPECT_FLOAT_EQ(c.clips[k].duration, c.clips[k].end_time()) << c.clips[k].name;
    }
    EXPECT_NEAR(rest_height(c.skeleton), e.height, 1e-3f * e.height);
    EXPECT_NO_THROW(c.skeleton.validate(c.path));
    EXPECT_NE(c.asset, nullptr);
  }
}

TEST(GltfRead, LoadCharacterDispatchesOnTheExtension) {
  const Character c = io::load_character(data_path("Fox.glb")).take();
  EXPECT_EQ(c.skeleton.joint_count(), 24);
  const Result<Character> r = io::load_character(data_path("README.md"));
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.error().what()).find("README.md"), std::string::npos);
}

TEST(GltfRead, RobotBindPoseIsATPoseWhileTheNodePoseHasTheArmsDown) {
  const Character c = load(data_path("RobotExpressive.glb"));
  const Skeleton& s = c.skeleton;
  const int upper = s.find("UpperArm.L"), lower = s.find("LowerArm.L");
  ASSERT_GE(upper, 0);
  ASSERT_GE(lower, 0);
  const float bind = degrees_below_horizontal(s.bind_world[upper], s.bind_world[lower]);
  EXPECT_LT(std::abs(bind), 2.0f) << bind << " degrees";
  std::vector<glm::mat4> node_world(s.joint_count());
  local_to_world(s, s.node_local, s.ancestor_world, node_world);
  const float node = degrees_below_horizontal(node_world[upper], node_world[lower]);
  EXPECT_GT(node, 50.0f) << node << " degrees";
}

TEST(GltfRead, InverseBindMatricesAreReadInTheSpaceThatMatchesTheNodes) {
  for (const ExpectedFile& e : expected_files()) {
    SCOPED_TRACE(e.file);
    const Character c = load(data_path(e.file));
    EXPECT_EQ(has_note(c, "skinned mesh node's space"), e.mesh_space_ibm);
  }
}

TEST(GltfRead, BindWorldOffsetAndRestLocalAgree) {
  for (const ExpectedFile& e : expected_files()) {
    SCOPED_TRACE(e.file);
    const Character c = load(data_path(e.file));
    const Skeleton& s = c.skeleton;
    const float height = rest_height(s);
    std::vector<glm::mat4> fk(s.joint_count());
    local_to_world(s, s.rest_local, s.ancestor_world, fk);
    for (int j = 0; j < s.joint_count(); ++j) {
      const glm::mat4 product = s.bind_world[j] * s.offset[j];
      EXPECT_LE(max_abs_difference(product, glm::mat4(1.0f), 3), 1e-5f) << s.names[j];
      EXPECT_LE(glm::length(glm::vec3(product[3])), 1e-5f * height) << s.names[j];
      EXPECT_LE(glm::length(glm::vec3(fk[j][3] - s.bind_world[j][3])), 1e-5f * height) << s.names[j];
      for (int col = 0; col < 3; ++col) {
        const float length = glm::length(glm::vec3(s.bind_world[j][col]));
        EXPECT_LE(glm::length(glm::vec3(fk[j][col] - s.bind_world[j][col])), 1e-5f * length) << s.names[j];
      }
    }
  }
}

TEST(GltfRead, RobotDeformFlags) {
  const Character c = load(data_path("RobotExpressive.glb"));
  const Skeleton& s = c.skeleton;
  // Body, Head and UpperLeg.L carry rigid (unskinned) mesh nodes; LowerArm.L is weighted by the
  // skinned Hand.L mesh (skin 1, which lists the same joint nodes as skin 0).
  for (const char* name : {"Body", "Head", "UpperLeg.L", "LowerArm.L", "Foot.L", "Index2.L"}) {
    const int j = s.find(name);
    ASSERT_GE(j, 0) << name;
    EXPECT_TRUE(s.deforms[j]) << name;
  }
  // IK helpers, no geometry.
  for (const char* name : {"PoleTarget.L", "PoleTarget.R"}) {
    const int j = s.find(name);
    ASSERT_GE(j, 0) << name;
    EXPECT_FALSE(s.deforms[j]) << name;
  }
  EXPECT_TRUE(s.has_meshes);
}

TEST(GltfRead, RigifyHumanDeformsEveryJointBecauseEachBoneHasWeightedVertices) {
  // make_rigify_rigs.py gives every bone one rigidly weighted octahedron, so every joint (heels,
  // pelvis and breast bones included) has vertices with positive weight; counted from the file.
  const std::string path = data_path("rigify_human.glb");
  const Character c = load(path);
  const RawGltf raw = open_raw(path);
  const json& skin = raw.doc["skins"][0];
  std::set<std::string> weighted;
  for (const auto& mesh : raw.doc["meshes"])
    for (const auto& prim : mesh["primitives"]) {
      const std::vector<float> joints = accessor_values(raw, prim["attributes"]["JOINTS_0"]);
      const std::vector<float> weights = accessor_values(raw, prim["attributes"]["WEIGHTS_0"]);
      ASSERT_EQ(joints.size(), weights.size());
      for (size_t i = 0; i < joints.size(); ++i)
        if (weights[i] > 0.0f)
          weighted.insert(raw.doc["nodes"][skin["joints"][static_cast<int>(joints[i])].get<int>()]["name"].get<std::string>());
    }
  EXPECT_EQ(weighted.size(), 67u);
  for (int j = 0; j < c.skeleton.joint_count(); ++j) {
    EXPECT_TRUE(c.skeleton.deforms[j]) << c.skeleton.names[j];
    EXPECT_TRUE(weighted.count(c.skeleton.names[j])) << c.skeleton.names[j];
  }
}

TEST(GltfRead, KayKitClipsAnimateTheArmatureNode) {
  const Character c = load(data_path("KayKit_Rig_Medium_MovementBasic.glb"));
  ASSERT_EQ(c.skeleton.ancestors.size(), 1u);
  EXPECT_EQ(c.skeleton.ancestors[0].name, "Rig_Medium");
  EXPECT_FALSE(c.skeleton.has_meshes);
  ASSERT_FALSE(c.clips.empty());
  for (const Clip& clip : c.clips) {
    const int on_armature = static_cast<int>(
        std::count_if(clip.channels.begin(), clip.channels.end(), [](const Channel& ch) { return ch.target == -1; }));
    EXPECT_EQ(on_armature, 3) << clip.name;  // translation, rotation and scale of Rig_Medium
    for (const Channel& ch : clip.channels) EXPECT_GE(ch.target, -1) << clip.name;
  }
}

TEST(GltfRead, FindClipByName) {
  const Character c = load(data_path("Fox.glb"));
  EXPECT_EQ(c.find_clip("Run"), 2);
  EXPECT_EQ(c.find_clip("Survey"), 0);
  EXPECT_EQ(c.find_clip(""), 0);
  EXPECT_EQ(c.find_clip("run"), -1);
  EXPECT_EQ(c.find_clip("Gallop"), -1);
  const Character manny = load(data_path("kaykit_mannequin/manny_med_mod.gltf"));
  EXPECT_EQ(manny.find_clip(""), -1);
}

// New clips for a round trip: each clip resampled at its own frame times, or for a file without
// clips a small made-up motion bending every joint a little more each frame.
struct Resampled {
  std::vector<Clip> clips;
  std::vector<DenseClip> dense;
};

Resampled resample(const Character& c) {
  Resampled r;
  const Skeleton& s = c.skeleton;
  for (const Clip& clip : c.clips) {
    r.dense.push_back(sample_dense(s, clip));
    r.clips.push_back(clip_from_dense(s, "resampled " + clip.name, r.dense.back()));
  }
  if (c.clips.empty()) {
    DenseClip d;
    d.frames = 4;
    d.joints = s.joint_count();
    for (int f = 0; f < d.frames; ++f) {
      d.times.push_back(f / 30.0f);
      d.ancestor_world.push_back(s.ancestor_world);
      for (int j = 0; j < s.joint_count(); ++j) {
        Transform t = s.node_local[j];
        t.rotation = glm::angleAxis(0.1f * f, glm::normalize(glm::vec3(1.0f, 0.5f * j, 0.25f))) * t.rotation;
        d.local.push_back(t);
      }
    }
    r.dense.push_back(d);
    r.clips.push_back(clip_from_dense(s, "bend", d));
  }
  return r;
}

void expect_round_trip(const std::string& input, const std::string& output) {
  const Character original = load(input);
  const Resampled resampled = resample(original);
  const io::Status written = io::write_gltf(original, resampled.clips, output);
  ASSERT_TRUE(written.ok()) << written.error().what();
  const Character back = load(output);
  EXPECT_EQ(back.skeleton.names, original.skeleton.names);
  EXPECT_EQ(back.skeleton.parents, original.skeleton.parents);
  ASSERT_EQ(back.clips.size(), original.clips.size() + resampled.clips.size());
  for (size_t k = 0; k < original.clips.size(); ++k) {
    EXPECT_EQ(back.clips[k].name, original.clips[k].name);
    EXPECT_EQ(back.clips[k].duration, original.clips[k].duration);
  }
  const float height = rest_height(original.skeleton);
  EXPECT_NEAR(rest_height(back.skeleton), height, 1e-6f * height);
  const auto pairs = testing::joints_by_name(original.skeleton, back.skeleton);
  ASSERT_EQ(static_cast<int>(pairs.size()), original.skeleton.joint_count());
  for (size_t k = 0; k < resampled.clips.size(); ++k) {
    const Clip& clip = back.clips[original.clips.size() + k];
    SCOPED_TRACE(clip.name);
    EXPECT_EQ(clip.name, resampled.clips[k].name);
    EXPECT_FLOAT_EQ(clip.duration, resampled.clips[k].duration);
    if (k < original.clips.size()) {
      EXPECT_FLOAT_EQ(clip.duration, original.clips[k].duration);
    }
    EXPECT_EQ(clip.frame_times, resampled.dense[k].times);
    const DenseClip again = sample_dense(back.skeleton, clip, resampled.dense[k].times);
    const auto want = testing::world_positions(original.skeleton, resampled.dense[k]);
    const auto got = testing::world_positions(back.skeleton, again);
    EXPECT_POSES_NEAR(got, want, pairs, height, 1e-6f);
  }

  // Every original element is still there, with the images byte for byte.
  const RawGltf in = open_raw(input), out = open_raw(output);
  for (const char* element : {"nodes", "meshes", "materials", "textures", "images", "samplers", "skins", "scenes"})
    EXPECT_EQ(out.doc.value(element, json::array()).size(), in.doc.value(element, json::array()).size()) << element;
  EXPECT_EQ(out.doc.value("animations", json::array()).size(), back.clips.size());
  for (size_t i = 0; i < in.doc.value("images", json::array()).size(); ++i)
    EXPECT_TRUE(image_bytes(out, static_cast<int>(i)) == image_bytes(in, static_cast<int>(i))) << "image " << i;
  if (fs::path(output).extension() == ".glb") {
    EXPECT_EQ(out.buffers.size(), 1u);
    for (const auto& image : out.doc.value("images", json::array())) EXPECT_FALSE(image.contains("uri"));
  } else {
    for (const auto& b : out.doc["buffers"]) EXPECT_TRUE(fs::is_regular_file(out.folder / b["uri"].get<std::string>()));
  }
  // The original buffer bytes come first, unchanged; new data is appended.
  ASSERT_FALSE(in.buffers.empty());
  ASSERT_FALSE(out.buffers.empty());
  EXPECT_TRUE(out.buffers[0].compare(0, in.buffers[0].size(), in.buffers[0]) == 0);
}

TEST(GltfWrite, RoundTripThroughGlb) {
  TempDir dir;
  for (const ExpectedFile& e : expected_files()) {
    SCOPED_TRACE(e.file);
    expect_round_trip(data_path(e.file), dir.file(fs::path(e.file).stem().string() + "_out.glb"));
  }
}

TEST(GltfWrite, RoundTripThroughGltf) {
  TempDir dir;
  for (const ExpectedFile& e : expected_files()) {
    SCOPED_TRACE(e.file);
    const std::string stem = fs::path(e.file).stem().string();
    fs::create_directories(dir.path / stem);
    expect_round_trip(data_path(e.file), dir.file(stem + "/" + stem + "_out.gltf"));
  }
}

void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

std::set<std::string> listing(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) names.insert(entry.path().filename().string());
  return names;
}

TEST(GltfWrite, SecondBufferAndImageNamesThatNeedCare) {
  // CesiumMan with a second buffer holding a third image, and two image files of the same name
  // (with a space, %-escaped in the URI) in different folders.
  TempDir dir;
  const fs::path in = dir.path / "in", out = dir.path / "out";
  const std::string jpg = read_all(data_path("cesiumman/CesiumMan_img0.jpg"));
  const std::string other = jpg + "other";
  fs::create_directories(in / "sub dir");
  fs::create_directories(in / "other");
  fs::create_directories(out);
  fs::copy_file(data_path("cesiumman/CesiumMan_data.bin"), in / "CesiumMan_data.bin");
  write_bytes(in / "sub dir" / "Cesium Man.jpg", jpg);
  write_bytes(in / "other" / "Cesium Man.jpg", other);
  write_bytes(in / "extra.bin", jpg);
  json doc = json::parse(read_all(data_path("cesiumman/CesiumMan.gltf")));
  doc["images"] = json::array({{{"uri", "sub%20dir/Cesium%20Man.jpg"}},
                               {{"uri", "other/Cesium%20Man.jpg"}},
                               {{"bufferView", doc["bufferViews"].size()}, {"mimeType", "image/jpeg"}}});
  doc["bufferViews"].push_back({{"buffer", 1}, {"byteOffset", 0}, {"byteLength", jpg.size()}});
  doc["buffers"].push_back({{"uri", "extra.bin"}, {"byteLength", jpg.size()}});
  write_bytes(in / "CesiumMan.gltf", doc.dump());
  const Character c = load((in / "CesiumMan.gltf").string());
  EXPECT_FALSE(has_note(c, "cannot be read"));

  ASSERT_TRUE(io::write_gltf(c, {}, (out / "my model.gltf").string()).ok());
  EXPECT_EQ(listing(out), (std::set<std::string>{"my model.gltf", "my model.bin", "my model_1.bin", "Cesium Man.jpg",
                                                 "Cesium Man_1.jpg"}));
  const json written = json::parse(read_all(out / "my model.gltf"));
  EXPECT_EQ(written["buffers"][0]["uri"], "my%20model.bin");
  EXPECT_EQ(written["buffers"][1]["uri"], "my%20model_1.bin");
  EXPECT_EQ(written["images"][0]["uri"], "Cesium%20Man.jpg");
  EXPECT_EQ(written["images"][1]["uri"], "Cesium%20Man_1.jpg");
  EXPECT_TRUE(read_all(out / "Cesium Man.jpg") == jpg);
  EXPECT_TRUE(read_all(out / "Cesium Man_1.jpg") == other);
  const Character again = load((out / "my model.gltf").string());
  EXPECT_FALSE(has_note(again, "cannot be read"));
  EXPECT_EQ(again.skeleton.names, c.skeleton.names);

  ASSERT_TRUE(io::write_gltf(c, {}, (out / "packed.glb").string()).ok());
  const RawGltf glb = open_raw((out / "packed.glb").string());
  EXPECT_EQ(glb.buffers.size(), 1u);
  ASSERT_EQ(glb.doc["images"].size(), 3u);
  EXPECT_TRUE(image_bytes(glb, 0) == jpg);
  EXPECT_TRUE(image_bytes(glb, 1) == other);
  EXPECT_TRUE(image_bytes(glb, 2) == jpg);
  EXPECT_EQ(load((out / "packed.glb").string()).skeleton.names, c.skeleton.names);
}

TEST(GltfWrite, CesiumManTextureIsCopiedBesideTheGltfAndEmbeddedInTheGlb) {
  TempDir dir;
  const Character c = load(data_path("cesiumman/CesiumMan.gltf"));
  const std::string jpg = read_all(data_path("cesiumman/CesiumMan_img0.jpg"));
  ASSERT_GT(jpg.size(), 1000u);
  ASSERT_TRUE(io::write_gltf(c, {}, dir.file("man.gltf")).ok());
  EXPECT_EQ(read_all(dir.path / "CesiumMan_img0.jpg"), jpg);
  EXPECT_TRUE(fs::is_regular_file(dir.path / "man.bin"));
  ASSERT_TRUE(io::write_gltf(c, {}, dir.file("man.glb")).ok());
  const RawGltf glb = open_raw(dir.file("man.glb"));
  EXPECT_TRUE(image_bytes(glb, 0) == jpg);
  EXPECT_EQ(glb.doc["images"][0].value("mimeType", ""), "image/jpeg");
  // Nothing else was left in the folder (no temporary files or folders).
  EXPECT_EQ(listing(dir.path), (std::set<std::string>{"CesiumMan_img0.jpg", "man.bin", "man.glb", "man.gltf"}));
}

TEST(GltfWrite, RejectsAnUnknownExtensionAndChannelsOnUnknownJoints) {
  TempDir dir;
  const Character c = load(data_path("Fox.glb"));
  const io::Status bad_ext = io::write_gltf(c, {}, dir.file("fox.fbx"));
  ASSERT_FALSE(bad_ext.ok());
  EXPECT_NE(std::string(bad_ext.error().what()).find("fox.fbx"), std::string::npos);
  Clip clip;
  clip.name = "broken";
  clip.channels.push_back({99, ChannelPath::kRotation, Interpolation::kLinear, {0.0f}, {0, 0, 0, 1}});
  const io::Status bad_joint = io::write_gltf(c, std::vector<Clip>{clip}, dir.file("fox.glb"));
  ASSERT_FALSE(bad_joint.ok());
  EXPECT_NE(std::string(bad_joint.error().what()).find("broken"), std::string::npos);
  EXPECT_TRUE(fs::is_empty(dir.path));
}

// The Khronos validator: present when tests/tools/setup.sh has run and node is on PATH.
std::optional<std::string> validator_missing() {
  const fs::path tools(CHAINSHIFT_TOOLS_DIR);
  if (!fs::is_regular_file(tools / "validate_gltf.js")) return "tests/tools/validate_gltf.js is missing";
  if (!fs::is_regular_file(tools / "node_modules" / "gltf-validator" / "package.json"))
    return "gltf-validator is not installed (run tests/tools/setup.sh)";
  if (std::system("node --version >/dev/null 2>&1") != 0) return "node is not on PATH (run tests/tools/setup.sh)";
  return std::nullopt;
}

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char ch : s) out += ch == '\'' ? std::string("'\\''") : std::string(1, ch);
  return out + "'";
}

// One validator report per file, keyed by the path as given.
std::map<std::string, json> validate(const std::vector<std::string>& files) {
  std::string command = "node " + shell_quote(std::string(CHAINSHIFT_TOOLS_DIR) + "/validate_gltf.js");
  for (const auto& f : files) command += " " + shell_quote(f);
  std::map<std::string, json> reports;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) {
    ADD_FAILURE() << "cannot run " << command;
    return reports;
  }
  std::string text;
  char chunk[4096];
  size_t got;
  while ((got = std::fread(chunk, 1, sizeof chunk, pipe)) > 0) text.append(chunk, got);
  const int status = pclose(pipe);
  EXPECT_EQ(status, 0) << command << "\n" << text;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.empty()) continue;
    json report = json::parse(line, nullptr, false);
    if (report.is_discarded() || !report.contains("file")) {
      ADD_FAILURE() << "unexpected validator output: " << line;
      continue;
    }
    reports[report["file"].get<std::string>()] = report;
  }
  return reports;
}

TEST(GltfWrite, KhronosValidatorFindsNoNewErrorsInWhatWeWrite) {
  if (const auto missing = validator_missing()) {
    const char* ci = std::getenv("CI");
    if (ci && std::string(ci) == "true") {
      FAIL() << *missing << " (required under CI=true)";
    }
    GTEST_SKIP() << *missing;
  }
  TempDir dir;
  std::vector<std::string> files;
  std::map<std::string, std::string> input_of;
  for (const ExpectedFile& e : expected_files()) {
    const std::string input = data_path(e.file);
    const Character c = load(input);
    const Resampled resampled = resample(c);
    const std::string stem = fs::path(e.file).stem().string();
    fs::create_directories(dir.path / stem);
    files.push_back(input);
    for (const char* ext : {".glb", ".gltf"}) {
      const std::string out = dir.file(stem + "/" + stem + "_out" + ext);
      const io::Status written = io::write_gltf(c, resampled.clips, out);
      ASSERT_TRUE(written.ok()) << written.error().what();
      files.push_back(out);
      input_of[out] = input;
    }
  }
  const std::map<std::string, json> reports = validate(files);
  ASSERT_EQ(reports.size(), files.size());
  for (const auto& [out, input] : input_of) {
    SCOPED_TRACE(out);
    const json& before = reports.at(input);
    const json& after = reports.at(out);
    ASSERT_FALSE(before.contains("failure")) << before.dump();
    ASSERT_FALSE(after.contains("failure")) << after.dump();
    for (const auto& [code, count] : after["error_codes"].items()) {
      const int had = before["error_codes"].value(code, 0);
      EXPECT_LE(count.get<int>(), had) << code << ": " << count.get<int>() << " in the output, " << had << " in the input";
    }
    EXPECT_LE(after["errors"].get<int>(), before["errors"].get<int>());
  }
  // The known quirks of the inputs, as the data README measures them.
  EXPECT_GT(reports.at(data_path("Fox.glb"))["error_codes"].value("ANIMATION_SAMPLER_ACCESSOR_WITH_BYTESTRIDE", 0), 0);
  EXPECT_GT(reports.at(data_path("RobotExpressive.glb"))["error_codes"].value("ACCESSOR_WEIGHTS_NON_NORMALIZED", 0), 0);
  EXPECT_EQ(reports.at(data_path("cesiumman/CesiumMan.gltf"))["errors"].get<int>(), 0);
}

}  // namespace
}  // namespace chainshift
