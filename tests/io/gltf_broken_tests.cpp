// Broken glTF input, made at test time from the good files: every case must give an Error that names
// the file and the element, never a crash (CI also runs this suite under ASan and UBSan). Also the
// writer's failure paths: nothing partial is ever left behind.
#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <limits>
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


void write_bytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  ASSERT_TRUE(out.good()) << path;
}

uint32_t get32(const std::string& b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

void put32(std::string& b, size_t at, uint32_t v) { std::memcpy(b.data() + at, &v, 4); }

void put_float(std::string& b, size_t at, float v) { std::memcpy(b.data() + at, &v, 4); }

// A GLB split into its JSON document and BIN chunk, and put back together (4-byte padded chunks).
struct Glb {
  json doc;
  std::string bin;
};

Glb split_glb(const std::string& bytes) {
  const uint32_t json_length = get32(bytes, 12);
  Glb g;
  g.doc = json::parse(bytes.substr(20, json_length));
  const size_t bin_at = 20 + static_cast<size_t>(json_length);
  g.bin = bytes.substr(bin_at + 8, get32(bytes, bin_at));
  return g;
}

std::string join_glb(const std::string& json_text, const std::string& bin_data) {
  std::string text = json_text, bin = bin_data;
  while (text.size() % 4) text += ' ';
  while (bin.size() % 4) bin += '\0';
  std::string out(12, '\0');
  std::memcpy(out.data(), "glTF", 4);
  put32(out, 4, 2);
  std::string chunk(8, '\0');
  put32(chunk, 0, static_cast<uint32_t>(text.size()));
  put32(chunk, 4, 0x4E4F534A);
  out += chunk + text;
  put32(chunk, 0, static_cast<uint32_t>(bin.size()));
  put32(chunk, 4, 0x004E4942);
  out += chunk + bin;
  put32(out, 8, static_cast<uint32_t>(out.size()));
  return out;
}

// Byte position of element `element` of accessor `index` inside its buffer (strided views included).
size_t element_offset(const json& doc, int index, size_t element = 0) {
  const json& a = doc["accessors"][index];
  const json& view = doc["bufferViews"][a["bufferView"].get<int>()];
  const std::string type = a["type"];
  const size_t components = type == "SCALAR" ? 1 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : 16;
  const size_t stride = view.value("byteStride", 4 * components);  // float accessors only
  return view.value("byteOffset", size_t{0}) + a.value("byteOffset", size_t{0}) + element * stride;
}

// One broken file and the words its error message must contain (any one of them, ignoring case).
struct Case {
  std::string name;
  std::string path;
  std::vector<std::string> words;
};

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

class Corpus {
 public:
  explicit Corpus(const fs::path& root) : root_(root) {
    fox_ = read_all(data_path("Fox.glb"));
    cesium_ = json::parse(read_all(data_path("cesiumman/CesiumMan.gltf")));
  }
  const std::vector<Case>& cases() const { return cases_; }

  // Fox.glb with raw bytes changed.
  void glb_bytes(const std::string& name, std::vector<std::string> words, const std::function<void(std::string&)>& edit) {
    std::string bytes = fox_;
    edit(bytes);
    add(name + ".glb", bytes, std::move(words));
  }
  // Fox.glb with its JSON and/or BIN chunk changed, then packed again.
  void glb(const std::string& name, std::vector<std::string> words, const std::function<void(Glb&)>& edit,
           const std::function<void(std::string&)>& edit_text = {}) {
    Glb g = split_glb(fox_);
    edit(g);
    std::string text = g.doc.dump();
    if (edit_text) edit_text(text);
    add(name + ".glb", join_glb(text, g.bin), std::move(words));
  }
  // CesiumMan.gltf in a folder of its own with its .bin and .jpg, any of them changed.
  void cesium(const std::string& name, std::vector<std::string> words, const std::function<void(json&)>& edit,
              const std::function<void(std::string&)>& edit_text = {},
              const std::function<void(const json&, const fs::path&)>& edit_files = {}) {
    const fs::path folder = root_ / name;
    fs::create_directories(folder);
    for (const char* f : {"CesiumMan_data.bin", "CesiumMan_img0.jpg"})
      fs::copy_file(data_path(std::string("cesiumman/") + f), folder / f);
    json doc = cesium_;
    edit(doc);
    std::string text = doc.dump(1);
    if (edit_text) edit_text(text);
    const fs::path path = folder / "CesiumMan.gltf";
    write_bytes(path, text);
    if (edit_files) edit_files(doc, folder);
    cases_.push_back({name, path.string(), std::move(words)});
  }
  void text_file(const std::string& name, const std::string& text, std::vector<std::string> words) {
    add(name, text, std::move(words));
  }
  const std::string& fox() const { return fox_; }
  const json& cesium_doc() const { return cesium_; }

 private:
  void add(const std::string& file, const std::string& bytes, std::vector<std::string> words) {
    const fs::path path = root_ / file;
    write_bytes(path, bytes);
    cases_.push_back({file, path.string(), std::move(words)});
  }
  fs::path root_;
  std::string fox_;
  json cesium_;
  std::vector<Case> cases_;
};

// A number that survives json::dump and is then replaced in the text (JSON has no NaN or Inf).
constexpr double kMarker = 123456.75;
std::function<void(std::string&)> replace_marker(const std::string& with) {
  return [with](std::string& text) {
    const std::string marker = "123456.75";
    for (size_t at = text.find(marker); at != std::string::npos; at = text.find(marker, at + with.size()))
      text.replace(at, marker.size(), with);
  };
}

void build_corpus(Corpus& c) {
  const size_t size = c.fox().size();
  // Truncated GLB files.
  for (size_t cut : {size_t{0}, size_t{12}, size_t{20}, size_t{100}, size / 2, size - 1})
    c.glb_bytes("truncated_at_" + std::to_string(cut), {"truncated"}, [cut](std::string& b) { b.resize(cut); });
  // Corrupt GLB header and chunk layout.
  c.glb_bytes("bad_magic", {"magic"}, [](std::string& b) { b[3] = 'X'; });
  c.glb_bytes("version_1", {"version"}, [](std::string& b) { put32(b, 4, 1); });
  c.glb_bytes("length_too_large", {"length", "truncated"}, [](std::string& b) { put32(b, 8, get32(b, 8) + 400); });
  c.glb_bytes("length_too_small", {"length"}, [](std::string& b) { put32(b, 8, get32(b, 8) - 400); });
  c.glb_bytes("length_zero", {"length"}, [](std::string& b) { put32(b, 8, 0); });
  c.glb_bytes("json_chunk_too_long", {"chunk"}, [](std::string& b) { put32(b, 12, get32(b, 8)); });
  c.glb_bytes("json_chunk_huge", {"chunk"}, [](std::string& b) { put32(b, 12, 0xFFFFFFF0u); });
  c.glb_bytes("json_chunk_empty", {"chunk"}, [](std::string& b) { put32(b, 12, 0); });
  c.glb_bytes("json_chunk_type", {"chunk"}, [](std::string& b) { put32(b, 16, 0x12345678); });
  c.glb_bytes("bin_chunk_past_end", {"chunk"}, [](std::string& b) {
    const size_t bin_at = 20 + get32(b, 12);
    put32(b, bin_at, get32(b, bin_at) + 4);  // 8 bytes short of the chunk header's own size check
  });
  c.glb_bytes("bin_chunk_type", {"chunk"}, [](std::string& b) { put32(b, 20 + get32(b, 12) + 4, 0x41414141); });
  c.glb_bytes("bin_chunk_unaligned", {"chunk"}, [](std::string& b) {
    const size_t bin_at = 20 + get32(b, 12);
    put32(b, bin_at, get32(b, bin_at) - 1);
  });
  c.glb("buffer_longer_than_bin_chunk", {"buffer", "byteLength"},
        [](Glb& g) { g.doc["buffers"][0]["byteLength"] = g.bin.size() + 64; });
  c.glb("json_in_glb_garbage", {"JSON"}, [](Glb&) {}, [](std::string& t) { t = "{\"asset\": {\"version\": \"2.0\"}, ]]]"; });
  c.glb("json_nested_too_deep", {"JSON", "nest"}, [](Glb&) {},
        [](std::string& t) { t.insert(1, "\"extras\":" + std::string(100000, '[') + std::string(100000, ']') + ","); });

  // Index and count errors in Fox.glb.
  c.glb("fox_cycle", {"cycle"}, [](Glb& g) { g.doc["nodes"][8]["children"] = json::array({0}); });
  c.glb("fox_image_view_past_buffer", {"bufferView 7", "image"},
        [](Glb& g) { g.doc["bufferViews"][7]["byteLength"] = g.bin.size() * 4; });
  c.glb("fox_view_offset_huge", {"bufferView 0"},
        [](Glb& g) { g.doc["bufferViews"][0]["byteOffset"] = std::numeric_limits<uint64_t>::max() - 8; });
  c.glb("fox_image_view_offset_huge", {"bufferView 7", "image"},
        [](Glb& g) { g.doc["bufferViews"][7]["byteOffset"] = std::numeric_limits<uint64_t>::max() - 8; });
  c.glb("fox_accessor_offset_huge", {"accessor 4"},
        [](Glb& g) { g.doc["accessors"][4]["byteOffset"] = std::numeric_limits<uint64_t>::max() - 8; });
  c.glb("fox_ibm_nan", {"inverseBindMatrices"}, [](Glb& g) {
    put_float(g.bin, element_offset(g.doc, 4, 3) + 4 * 13, std::numeric_limits<float>::quiet_NaN());
  });
  c.glb("fox_key_time_nan", {"input", "finite"}, [](Glb& g) {
    put_float(g.bin, element_offset(g.doc, 5, 2), std::numeric_limits<float>::quiet_NaN());
  });
  c.glb("fox_rotation_key_zero", {"quaternion"}, [](Glb& g) {
    // Survey channel 0 (rotation of node 8, b_Head_05): key 3 becomes (0, 0, 0, 0).
    for (int i = 0; i < 4; ++i) put_float(g.bin, element_offset(g.doc, 6, 3) + 4 * i, 0.0f);
  });
  c.glb("fox_no_skin", {"skin"}, [](Glb& g) {
    g.doc.erase("skins");
    g.doc["nodes"][1].erase("skin");
  });

  // JSON that does not parse.
  const std::string cesium_text = read_all(data_path("cesiumman/CesiumMan.gltf"));
  c.cesium("json_truncated", {"JSON"}, [](json&) {}, [&](std::string& t) { t = cesium_text.substr(0, cesium_text.size() / 2); });
  c.cesium("json_garbage", {"JSON"}, [](json&) {}, [](std::string& t) { t = "this is not glTF {{{ ]]"; });
  c.cesium("json_empty", {"JSON", "empty"}, [](json&) {}, [](std::string& t) { t.clear(); });
  c.cesium("json_array", {"JSON", "object"}, [](json&) {}, [](std::string& t) { t = "[1, 2, 3]"; });
  c.cesium("json_no_asset", {"asset"}, [](json& d) { d.erase("asset"); });

  // Buffers.
  c.cesium("bin_missing", {"CesiumMan_data.bin"}, [](json&) {}, {},
           [](const json&, const fs::path& folder) { fs::remove(folder / "CesiumMan_data.bin"); });
  c.cesium("bin_truncated", {"CesiumMan_data.bin"}, [](json&) {}, {}, [](const json&, const fs::path& folder) {
    fs::resize_file(folder / "CesiumMan_data.bin", fs::file_size(folder / "CesiumMan_data.bin") / 2);
  });
  c.cesium("bin_empty", {"CesiumMan_data.bin"}, [](json&) {}, {},
           [](const json&, const fs::path& folder) { fs::resize_file(folder / "CesiumMan_data.bin", 0); });
  c.cesium("buffer_index", {"buffer 5"}, [](json& d) { d["bufferViews"][0]["buffer"] = 5; });
  c.cesium("buffer_view_past_buffer", {"bufferView 7"}, [](json& d) { d["bufferViews"][7]["byteLength"] = 1 << 24; });

  // Out-of-range indices.
  c.cesium("skin_joint_999", {"skin 0", "joint"}, [](json& d) { d["skins"][0]["joints"][5] = 999; });
  c.cesium("skin_joint_negative", {"skin 0", "joint"}, [](json& d) { d["skins"][0]["joints"][5] = -3; });
  c.cesium("skin_joint_twice", {"skin 0"}, [](json& d) { d["skins"][0]["joints"][5] = d["skins"][0]["joints"][4]; });
  c.cesium("skin_no_joints", {"skin 0"}, [](json& d) { d["skins"][0]["joints"] = json::array(); });
  c.cesium("skin_skeleton_999", {"skin 0", "skeleton"}, [](json& d) { d["skins"][0]["skeleton"] = 999; });
  c.cesium("ibm_accessor_999", {"accessor 999"}, [](json& d) { d["skins"][0]["inverseBindMatrices"] = 999; });
  c.cesium("sampler_input_999", {"accessor 999"}, [](json& d) { d["animations"][0]["samplers"][0]["input"] = 999; });
  c.cesium("sampler_output_999", {"accessor 999"}, [](json& d) { d["animations"][0]["samplers"][0]["output"] = 999; });
  c.cesium("position_accessor_999", {"accessor 999"},
           [](json& d) { d["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 999; });
  c.cesium("indices_accessor_999", {"accessor"}, [](json& d) { d["meshes"][0]["primitives"][0]["indices"] = 999; });
  c.cesium("material_999", {"material 999"}, [](json& d) { d["meshes"][0]["primitives"][0]["material"] = 999; });
  c.cesium("texture_999", {"texture 999"},
           [](json& d) { d["materials"][0]["pbrMetallicRoughness"]["baseColorTexture"]["index"] = 999; });
  c.cesium("texture_source_999", {"image 999"}, [](json& d) { d["textures"][0]["source"] = 999; });
  c.cesium("texture_sampler_999", {"sampler 999"}, [](json& d) { d["textures"][0]["sampler"] = 999; });
  c.cesium("node_child_999", {"node 3", "child"}, [](json& d) { d["nodes"][3]["children"].push_back(999); });
  c.cesium("node_mesh_999", {"mesh 999"}, [](json& d) { d["nodes"][2]["mesh"] = 999; });
  c.cesium("node_skin_999", {"skin 999"}, [](json& d) { d["nodes"][2]["skin"] = 999; });
  c.cesium("node_camera_999", {"camera 999"}, [](json& d) { d["nodes"][2]["camera"] = 999; });
  c.cesium("scene_node_999", {"scene 0"}, [](json& d) { d["scenes"][0]["nodes"].push_back(999); });
  c.cesium("default_scene_999", {"scene"}, [](json& d) { d["scene"] = 999; });
  c.cesium("channel_sampler_999", {"sampler 999"}, [](json& d) { d["animations"][0]["channels"][0]["sampler"] = 999; });
  c.cesium("channel_node_999", {"node 999"}, [](json& d) { d["animations"][0]["channels"][0]["target"]["node"] = 999; });
  c.cesium("ibm_buffer_view_999", {"bufferView 999"},
           [](json& d) { d["accessors"][d["skins"][0]["inverseBindMatrices"].get<int>()]["bufferView"] = 999; });
  c.cesium("position_buffer_view_999", {"bufferView 999"}, [](json& d) {
    d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()]["bufferView"] = 999;
  });
  c.cesium("image_buffer_view_999", {"bufferView 999", "image"}, [](json& d) {
    d["images"][0].erase("uri");
    d["images"][0]["bufferView"] = 999;
    d["images"][0]["mimeType"] = "image/jpeg";
  });

  // Hierarchy.
  c.cesium("cycle_root_under_leaf", {"cycle"}, [](json& d) { d["nodes"][7]["children"] = json::array({0}); });
  c.cesium("cycle_own_child", {"cycle"}, [](json& d) { d["nodes"][7]["children"] = json::array({7}); });
  c.cesium("two_parents", {"parent"}, [](json& d) { d["nodes"][7]["children"] = json::array({9}); });

  // Non-finite and degenerate values.
  c.cesium("translation_inf", {"node 5", "translation"}, [](json& d) { d["nodes"][5]["translation"][1] = kMarker; },
           replace_marker("1e999"));
  c.cesium("translation_minus_inf", {"node 5", "translation"}, [](json& d) { d["nodes"][5]["translation"][0] = kMarker; },
           replace_marker("-1e999"));
  c.cesium("translation_nan", {"JSON"}, [](json& d) { d["nodes"][5]["translation"][1] = kMarker; }, replace_marker("NaN"));
  c.cesium("scale_inf", {"node 5", "scale"}, [](json& d) { d["nodes"][5]["scale"][2] = kMarker; }, replace_marker("1e999"));
  c.cesium("matrix_inf", {"node 0", "matrix"}, [](json& d) { d["nodes"][0]["matrix"][5] = kMarker; }, replace_marker("1e999"));
  c.cesium("matrix_short", {"node 0", "matrix"}, [](json& d) { d["nodes"][0]["matrix"].erase(15); });
  c.cesium("translation_short", {"node 5", "translation"}, [](json& d) { d["nodes"][5]["translation"].erase(2); });
  c.cesium("rotation_zero", {"node 5", "quaternion"}, [](json& d) { d["nodes"][5]["rotation"] = json::array({0, 0, 0, 0}); });
  c.cesium("ibm_nan", {"inverseBindMatrices"}, [](json&) {}, {}, [](const json& d, const fs::path& folder) {
    std::string bin = read_all(folder / "CesiumMan_data.bin");
    put_float(bin, element_offset(d, d["skins"][0]["inverseBindMatrices"], 2) + 4 * 12,
              std::numeric_limits<float>::quiet_NaN());
    write_bytes(folder / "CesiumMan_data.bin", bin);
  });
  c.cesium("ibm_inf", {"inverseBindMatrices"}, [](json&) {}, {}, [](const json& d, const fs::path& folder) {
    std::string bin = read_all(folder / "CesiumMan_data.bin");
    put_float(bin, element_offset(d, d["skins"][0]["inverseBindMatrices"], 4) + 4 * 5,
              std::numeric_limits<float>::infinity());
    write_bytes(folder / "CesiumMan_data.bin", bin);
  });
  c.cesium("ibm_singular", {"inverse bind matrix"}, [](json&) {}, {}, [](const json& d, const fs::path& folder) {
    std::string bin = read_all(folder / "CesiumMan_data.bin");
    for (int i = 0; i < 16; ++i) put_float(bin, element_offset(d, d["skins"][0]["inverseBindMatrices"], 3) + 4 * i, 0.0f);
    write_bytes(folder / "CesiumMan_data.bin", bin);
  });
  c.cesium("ibm_projective", {"inverse bind matrix"}, [](json&) {}, {}, [](const json& d, const fs::path& folder) {
    std::string bin = read_all(folder / "CesiumMan_data.bin");
    put_float(bin, element_offset(d, d["skins"][0]["inverseBindMatrices"], 3) + 4 * 3, 0.5f);
    write_bytes(folder / "CesiumMan_data.bin", bin);
  });
  c.cesium("ibm_wrong_type", {"accessor"},
           [](json& d) { d["accessors"][d["skins"][0]["inverseBindMatrices"].get<int>()]["type"] = "VEC4"; });
  c.cesium("ibm_too_few", {"skin 0", "inverse bind"},
           [](json& d) { d["accessors"][d["skins"][0]["inverseBindMatrices"].get<int>()]["count"] = 10; });

  // Names and counts.
  c.cesium("duplicate_joint_names", {"duplicate"}, [](json& d) { d["nodes"][4]["name"] = d["nodes"][8]["name"]; });
  c.cesium("ibm_count_past_view", {"accessor"},
           [](json& d) { d["accessors"][d["skins"][0]["inverseBindMatrices"].get<int>()]["count"] = 1000; });
  c.cesium("position_count_past_view", {"accessor"}, [](json& d) {
    json& a = d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["POSITION"].get<int>()];
    a["count"] = a["count"].get<int>() * 10;
  });
  c.cesium("accessor_count_zero", {"accessor"},
           [](json& d) { d["accessors"][d["meshes"][0]["primitives"][0]["attributes"]["NORMAL"].get<int>()]["count"] = 0; });
  c.cesium("joints_past_skin", {"JOINTS_0"}, [](json& d) {
    json& joints = d["skins"][0]["joints"];
    joints.erase(joints.begin() + 3, joints.end());
  });

  // Animation data.
  c.cesium("animation_input_zero_count", {"animation 0", "key", "accessor 6"},
           [](json& d) { d["accessors"][d["animations"][0]["samplers"][0]["input"].get<int>()]["count"] = 0; });
  c.cesium("animation_output_short", {"animation 0", "output"},
           [](json& d) { d["accessors"][d["animations"][0]["samplers"][0]["output"].get<int>()]["count"] = 10; });
  c.cesium("animation_interpolation", {"animation 0", "interpolation"},
           [](json& d) { d["animations"][0]["samplers"][0]["interpolation"] = "SMOOTH"; });
  c.cesium("animation_path", {"animation 0", "path"},
           [](json& d) { d["animations"][0]["channels"][0]["target"]["path"] = "position"; });
  c.cesium("key_times_equal", {"increasing"}, [](json&) {}, {}, [](const json& d, const fs::path& folder) {
    std::string bin = read_all(folder / "CesiumMan_data.bin");
    const int input = d["animations"][0]["samplers"][0]["input"];
    float first;
    std::memcpy(&first, bin.data() + element_offset(d, input, 0), 4);
    put_float(bin, element_offset(d, input, 1), first);
    write_bytes(folder / "CesiumMan_data.bin", bin);
  });
  c.cesium("key_times_decreasing", {"increasing"}, [](json&) {}, {}, [](const json& d, const fs::path& folder) {
    std::string bin = read_all(folder / "CesiumMan_data.bin");
    put_float(bin, element_offset(d, d["animations"][0]["samplers"][0]["input"], 20), 0.01f);
    write_bytes(folder / "CesiumMan_data.bin", bin);
  });
}

TEST(GltfBroken, EveryCaseIsAnErrorNamingTheFileAndTheElement) {
  TempDir dir;
  Corpus corpus(dir.path);
  build_corpus(corpus);
  ASSERT_GE(corpus.cases().size(), 60u);
  for (const Case& c : corpus.cases()) {
    SCOPED_TRACE(c.name);
    const Result<Character> r = io::read_gltf(c.path);
    EXPECT_FALSE(r.ok()) << c.name << " was accepted";
    if (r.ok()) continue;
    const std::string message = r.error().what();
    if (std::getenv("CHAINSHIFT_PRINT_ERRORS")) std::printf("%-32s %s\n", c.name.c_str(), message.c_str());
    EXPECT_EQ(message.rfind(c.path, 0), 0u) << "the message does not start with the file: " << message;
    // Looked for after the path, which itself is named after the case.
    const std::string reason = lower(message.substr(std::min(message.size(), c.path.size())));
    const bool named = std::any_of(c.words.begin(), c.words.end(),
                                   [&](const std::string& w) { return reason.find(lower(w)) != std::string::npos; });
    EXPECT_TRUE(named) << "no word naming the element (" << ::testing::PrintToString(c.words) << ") in: " << message;
    // load_character takes the same path.
    EXPECT_FALSE(io::load_character(c.path).ok());
  }
}

TEST(GltfBroken, MissingFileAndFolder) {
  TempDir dir;
  for (const std::string& path : {dir.file("absent.glb"), dir.file("absent.gltf")}) {
    const Result<Character> r = io::read_gltf(path);
    ASSERT_FALSE(r.ok());
    EXPECT_EQ(std::string(r.error().what()).rfind(path, 0), 0u) << r.error().what();
  }
  const Result<Character> folder = io::read_gltf(dir.path.string());
  EXPECT_FALSE(folder.ok());
}

TEST(GltfBroken, ABinFileBesideTheWorkingFolderIsNotPickedUp) {
  // tinygltf also looks for external files in the process's working folder; a .gltf whose .bin is
  // missing must fail even when a file of that name happens to sit there.
  TempDir dir;
  fs::create_directories(dir.path / "model");
  fs::create_directories(dir.path / "cwd");
  fs::copy_file(data_path("cesiumman/CesiumMan.gltf"), dir.path / "model" / "CesiumMan.gltf");
  fs::copy_file(data_path("cesiumman/CesiumMan_data.bin"), dir.path / "cwd" / "CesiumMan_data.bin");
  fs::copy_file(data_path("cesiumman/CesiumMan_img0.jpg"), dir.path / "model" / "CesiumMan_img0.jpg");
  const fs::path previous = fs::current_path();
  fs::current_path(dir.path / "cwd");
  const Result<Character> r = io::read_gltf((dir.path / "model" / "CesiumMan.gltf").string());
  fs::current_path(previous);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.error().what()).find("CesiumMan_data.bin"), std::string::npos) << r.error().what();
}

TEST(GltfBroken, AMissingTextureIsANoteAndIsWrittenBackAsAReference) {
  TempDir dir;
  fs::copy_file(data_path("cesiumman/CesiumMan.gltf"), dir.path / "CesiumMan.gltf");
  fs::copy_file(data_path("cesiumman/CesiumMan_data.bin"), dir.path / "CesiumMan_data.bin");
  const Result<Character> r = io::read_gltf(dir.file("CesiumMan.gltf"));
  ASSERT_TRUE(r.ok()) << r.error().what();
  const Character& c = r.value();
  EXPECT_TRUE(std::any_of(c.notes.begin(), c.notes.end(),
                          [](const std::string& n) { return n.find("CesiumMan_img0.jpg") != std::string::npos; }));
  fs::create_directories(dir.path / "out");
  ASSERT_TRUE(io::write_gltf(c, {}, dir.file("out/man.gltf")).ok());
  EXPECT_FALSE(fs::exists(dir.path / "out" / "CesiumMan_img0.jpg"));  // no empty stand-in
  const json doc = json::parse(read_all(dir.path / "out" / "man.gltf"));
  EXPECT_EQ(doc["images"][0]["uri"], "CesiumMan_img0.jpg");
  ASSERT_TRUE(io::write_gltf(c, {}, dir.file("out/man.glb")).ok());
}

std::set<std::string> listing(const fs::path& folder) {
  std::set<std::string> names;
  for (const auto& entry : fs::directory_iterator(folder)) names.insert(entry.path().filename().string());
  return names;
}

TEST(GltfWriteFailure, IntoAMissingFolderGivesAnErrorAndLeavesNothing) {
  TempDir dir;
  const Character c = io::read_gltf(data_path("cesiumman/CesiumMan.gltf")).take();
  for (const char* name : {"missing/out.glb", "missing/out.gltf", "missing/deeper/out.glb"}) {
    const std::string path = dir.file(name);
    const io::Status s = io::write_gltf(c, {}, path);
    ASSERT_FALSE(s.ok()) << name;
    EXPECT_EQ(std::string(s.error().what()).rfind(path, 0), 0u) << s.error().what();
    EXPECT_NE(std::string(s.error().what()).find("folder"), std::string::npos) << s.error().what();
  }
  EXPECT_TRUE(fs::is_empty(dir.path));
}

TEST(GltfWriteFailure, AFailedMoveIntoPlaceLeavesNoPartialFileAndNoTemporaryFolder) {
  TempDir dir;
  const Character c = io::read_gltf(data_path("cesiumman/CesiumMan.gltf")).take();
  // The .glb's name is taken by a folder with something in it: the final rename fails.
  fs::create_directories(dir.path / "out.glb" / "keep");
  const io::Status glb = io::write_gltf(c, {}, dir.file("out.glb"));
  ASSERT_FALSE(glb.ok());
  EXPECT_EQ(std::string(glb.error().what()).rfind(dir.file("out.glb"), 0), 0u) << glb.error().what();
  EXPECT_EQ(listing(dir.path), (std::set<std::string>{"out.glb"}));
  EXPECT_TRUE(fs::is_directory(dir.path / "out.glb" / "keep"));

  // The .gltf's .bin name is taken by a folder: the JSON and the copied texture must not stay
  // behind, and an older out.gltf there is left as it was.
  fs::create_directories(dir.path / "out.bin" / "keep");
  std::ofstream(dir.path / "out.gltf") << "older";
  const io::Status gltf = io::write_gltf(c, {}, dir.file("out.gltf"));
  ASSERT_FALSE(gltf.ok());
  EXPECT_NE(std::string(gltf.error().what()).find("out.bin"), std::string::npos) << gltf.error().what();
  EXPECT_EQ(listing(dir.path), (std::set<std::string>{"out.glb", "out.bin", "out.gltf"}));
  EXPECT_TRUE(read_all(dir.path / "out.gltf") == "older");

  // The texture's name is taken by a folder: nothing new again, and an older out.bin is kept too.
  fs::remove_all(dir.path / "out.bin");
  std::ofstream(dir.path / "out.bin") << "older bin";
  fs::create_directories(dir.path / "CesiumMan_img0.jpg" / "keep");
  const io::Status image = io::write_gltf(c, {}, dir.file("out.gltf"));
  ASSERT_FALSE(image.ok());
  EXPECT_EQ(listing(dir.path), (std::set<std::string>{"out.glb", "out.bin", "out.gltf", "CesiumMan_img0.jpg"}));
  EXPECT_TRUE(read_all(dir.path / "out.gltf") == "older");
  EXPECT_TRUE(read_all(dir.path / "out.bin") == "older bin");
}

TEST(GltfWriteFailure, ATemporaryFolderThatCannotBeMadeIsAnError) {
  // A 250-character file name is legal, but the temporary folder named after it is not.
  TempDir dir;
  const Character c = io::read_gltf(data_path("Fox.glb")).take();
  const std::string path = dir.file(std::string(246, 'f') + ".glb");
  const io::Status s = io::write_gltf(c, {}, path);
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(std::string(s.error().what()).rfind(path, 0), 0u) << s.error().what();
  EXPECT_TRUE(fs::is_empty(dir.path));
}

TEST(GltfWriteFailure, BadNewClipsAreRejectedBeforeAnythingIsWritten) {
  TempDir dir;
  const Character c = io::read_gltf(data_path("Fox.glb")).take();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  struct Bad {
    const char* what;
    Channel channel;
  };
  const std::vector<Bad> bad = {
      {"NaN value", {3, ChannelPath::kTranslation, Interpolation::kLinear, {0.0f, 1.0f}, {0, 0, 0, nan, 0, 0}}},
      {"too few values", {3, ChannelPath::kRotation, Interpolation::kLinear, {0.0f, 1.0f}, {0, 0, 0, 1}}},
      {"times not increasing", {3, ChannelPath::kScale, Interpolation::kLinear, {1.0f, 1.0f}, {1, 1, 1, 1, 1, 1}}},
      {"NaN time", {3, ChannelPath::kScale, Interpolation::kLinear, {0.0f, nan}, {1, 1, 1, 1, 1, 1}}},
      {"zero quaternion", {3, ChannelPath::kRotation, Interpolation::kStep, {0.0f}, {0, 0, 0, 0}}},
  };
  for (const Bad& b : bad) {
    SCOPED_TRACE(b.what);
    Clip clip;
    clip.name = "bad clip";
    clip.channels.push_back(b.channel);
    const io::Status s = io::write_gltf(c, std::vector<Clip>{clip}, dir.file("out.glb"));
    ASSERT_FALSE(s.ok());
    EXPECT_NE(std::string(s.error().what()).find("bad clip"), std::string::npos) << s.error().what();
    EXPECT_TRUE(fs::is_empty(dir.path));
  }
}

}  // namespace
}  // namespace chainshift
