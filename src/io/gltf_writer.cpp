// glTF writer: the original document untouched plus new animations appended to buffer 0 (a .glb
// gets every buffer merged into its one BIN chunk, and its external images embedded).
#define TINYGLTF_IMPLEMENTATION


#include <tiny_gltf.h>
#undef TINYGLTF_IMPLEMENTATION

#include <algorithm>
#include <bit>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <set>
#include <span>
#include <string_view>

#include "chainshift/io.h"
#include "gltf_internal.h"
#include "io_util.h"

#include <nlohmann/json.hpp>

namespace chainshift::io {

namespace fs = std::filesystem;

namespace {

// Appends bytes to buffer 0 (4-byte aligned) as a new bufferView; returns its index.
int append_view(tinygltf::Model& m, const void* bytes, size_t size) {
  if (m.buffers.empty()) m.buffers.emplace_back();
  auto& data = m.buffers[0].data;
  while (data.size() % 4) data.push_back(0);
  tinygltf::BufferView v;
  v.buffer = 0;
  v.byteOffset = data.size();
  v.byteLength = size;
  const auto* p = static_cast<const unsigned char*>(bytes);
  data.insert(data.end(), p, p + size);
  m.bufferViews.push_back(v);
  return static_cast<int>(m.bufferViews.size()) - 1;
}

int append_accessor(tinygltf::Model& m, const std::vector<float>& values, int type, bool with_bounds) {
  const int comps = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(type));
  tinygltf::Accessor a;
  a.bufferView = append_view(m, values.data(), values.size() * sizeof(float));
  a.componentType = TINYGLTF_COMPONENT_TYPE_FLOAT;
  a.type = type;
  a.count = values.size() / comps;
  if (with_bounds && !values.empty()) {
    a.minValues.assign(comps, 1e300);
    a.maxValues.assign(comps, -1e300);
    for (size_t i = 0; i < values.size(); ++i) {
      a.minValues[i % comps] = std::min<double>(a.minValues[i % comps], values[i]);
      a.maxValues[i % comps] = std::max<double>(a.maxValues[i % comps], values[i]);
    }
  }
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

// Image files written beside a .gltf: one name per image, never one of the .bin names, always into
// `folder` (the writer's temporary folder), whatever folder tinygltf passes.
struct ImageFiles {
  fs::path folder;
  std::set<std::string> used;
  std::string failed;  // an image file that could not be written completely
};

// A URI for a file name we chose (letters, digits and -._~ as they are, the rest %-escaped).
std::string encode_uri_name(const std::string& name) {
  static const char* kHex = "0123456789ABCDEF";
  std::string out;
  for (unsigned char c : name) {
    if (std::isalnum(c) || c == '-' || c == '.' || c == '_' || c == '~') out += static_cast<char>(c);
    else out += std::string("%") + kHex[c >> 4] + kHex[c & 15];
  }
  return out;
}

// Writes an image's original bytes beside the .gltf under its own file name (a numbered variant
// when two images share one). Images that kept no bytes (their file was missing when read) and
// data URIs keep their original URI.
bool copy_image_bytes(const std::string*, const std::string* filename, const tinygltf::Image* image, bool,
                      std::string* out_uri, void* user) {
  if (image->uri.empty() || image->uri.rfind("data:", 0) == 0 || image->image.empty()) return false;
  auto* files = static_cast<ImageFiles*>(user);
  std::string name = percent_decode(*filename);
  // A name is one component inside the output's folder: no separator, no NUL, no "." or "..".
  if (name.empty() || name == "." || name == ".." || name.find_first_of(std::string("/\\\0", 3)) != std::string::npos)
    name = "image";
  const fs::path original(name);
  for (int k = 1; files->used.count(name); ++k)
    name = original.stem().string() + "_" + std::to_string(k) + original.extension().string();
  files->used.insert(name);
  const std::string_view bytes(reinterpret_cast<const char*>(image->image.data()), image->image.size());
  if (!write_file_checked(files->folder / name, bytes)) {
    files->failed = name;
    return false;
  }
  *out_uri = name == percent_decode(*filename) ? *filename : encode_uri_name(name);
  return true;
}

// Checks a new clip before anything is written: the glTF it becomes must be valid.
void check_new_clip(const std::string& out_path, const Clip& clip, size_t index) {
  for (size_t k = 0; k < clip.channels.size(); ++k) {
    const Channel& c = clip.channels[k];
    const std::string where = out_path + ": new clip " + std::to_string(index) + " ('" + clip.name + "') channel " +
                              std::to_string(k) + " (target " + std::to_string(c.target) + ")";
    const size_t per_key = static_cast<size_t>(c.components()) * (c.interpolation == Interpolation::kCubicSpline ? 3 : 1);
    if (c.values.size() != c.times.size() * per_key)
      throw Error(where + ": " + std::to_string(c.values.size()) + " values for " + std::to_string(c.times.size()) +
                  " key times (expected " + std::to_string(c.times.size() * per_key) + ")");
    for (size_t i = 0; i < c.times.size(); ++i) {
      if (!std::isfinite(c.times[i])) throw Error(where + ": key time " + std::to_string(i) + " is not finite");
      if (i > 0 && !(c.times[i] > c.times[i - 1]))
        throw Error(where + ": key times are not strictly increasing at key " + std::to_string(i));
    }
    for (size_t i = 0; i < c.values.size(); ++i)
      if (!std::isfinite(c.values[i])) throw Error(where + ": value " + std::to_string(i) + " is not finite");
    if (c.path == ChannelPath::kRotation)
      for (size_t i = 0; i < c.times.size(); ++i) {
        const float* q = c.values.data() + i * per_key + (per_key == 12 ? 4 : 0);
        if (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] < 1e-12f)
          throw Error(where + ": rotation key " + std::to_string(i) + " is a zero quaternion");
      }
  }
}

// The bytes write_gltf appends to buffer 0 at most: every new channel's key times and values, and
// for a .glb the other buffers and the external images it embeds, each with its 4-byte alignment.
// Reserved once, so buffer 0 grows in place instead of being copied at every doubling.
size_t bytes_to_append(const tinygltf::Model& m, std::span<const Clip> new_clips, bool binary) {
  size_t n = 0;
  for (const Clip& clip : new_clips)
    for (const Channel& c : clip.channels) n += (c.times.size() + c.values.size()) * sizeof(float) + 6;
  if (binary) {
    for (size_t b = 1; b < m.buffers.size(); ++b) n += m.buffers[b].data.size() + 3;
    for (const auto& image : m.images) n += image.image.size() + 3;
  }
  return n;
}

// A .glb holds one buffer: later buffers move into buffer 0 and their bufferViews follow.
void merge_buffers(tinygltf::Model& m) {
  if (m.buffers.size() < 2) return;
  auto& data = m.buffers[0].data;
  std::vector<size_t> base(m.buffers.size(), 0);
  for (size_t b = 1; b < m.buffers.size(); ++b) {
    while (data.size() % 4) data.push_back(0);
    base[b] = data.size();
    data.insert(data.end(), m.buffers[b].data.begin(), m.buffers[b].data.end());
  }
  for (auto& v : m.bufferViews) {
    v.byteOffset += base[static_cast<size_t>(v.buffer)];
    v.buffer = 0;
  }
  m.buffers.resize(1);
}

std::string mime_from_uri(const std::string& uri) {
  std::string ext = fs::path(uri).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".png") return "image/png";
  if (ext == ".jpg" || ext == ".jpeg") return "image/jpeg";
  if (ext == ".webp") return "image/webp";
  return "application/octet-stream";
}

// A skeleton-only document for a target that came from BVH: one node per joint under the ancestors.
std::shared_ptr<GltfAsset> skeleton_document(const Skeleton& s) {
  auto asset = std::make_shared<GltfAsset>();
  tinygltf::Model& m = asset->model;
  m.asset.version = "2.0";
  m.asset.generator = "chainshift";
  auto to_node = [](const std::string& name, const Transform& t) {
    tinygltf::Node n;
    n.name = name;
    n.translation = {t.translation.x, t.translation.y, t.translation.z};
    n.rotation = {t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w};
    if (t.scale != glm::vec3(1.0f)) n.scale = {t.scale.x, t.scale.y, t.scale.z};
    return n;
  };
  for (const auto& a : s.ancestors) {
    asset->ancestor_nodes.push_back(static_cast<int>(m.nodes.size()));
    m.nodes.push_back(to_node(a.name, a.rest));
    if (m.nodes.size() > 1) m.nodes[m.nodes.size() - 2].children.push_back(static_cast<int>(m.nodes.size()) - 1);
  }
  const int first = static_cast<int>(m.nodes.size());
  for (int j = 0; j < s.joint_count(); ++j) {
    asset->joint_nodes.push_back(first + j);
    m.nodes.push_back(to_node(s.names[j], s.rest_local[j]));
    const int parent_node = s.parents[j] >= 0 ? first + s.parents[j] : (first > 0 ? first - 1 : -1);
    if (parent_node >= 0) m.nodes[parent_node].children.push_back(first + j);
  }
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  m.scenes.push_back(scene);
  m.defaultScene = 0;
  return asset;
}

// An accessor over raw little-endian values (vertex attributes, indices, matrices).
int append_raw_accessor(tinygltf::Model& m, const void* data, size_t bytes, int component, int type, size_t count) {
  tinygltf::Accessor a;
  a.bufferView = append_view(m, data, bytes);
  a.componentType = component;
  a.type = type;
  a.count = count;
  m.accessors.push_back(a);
  return static_cast<int>(m.accessors.size()) - 1;
}

// The skeleton document with a character's meshes (io::read_meshes' form: bind-pose world space,
// skeleton joints) as skinned meshes: one skin over every joint (inverse bind = Skeleton::offset),
// one mesh node per primitive at the scene's root, one material per primitive (its base colour and
// texture; the images embedded in the buffer).
std::shared_ptr<GltfAsset> mesh_document(const Skeleton& s, const CharacterMeshes& meshes) {
  std::shared_ptr<GltfAsset> asset = skeleton_document(s);
  if (meshes.primitives.empty()) return asset;
  tinygltf::Model& m = asset->model;
  tinygltf::Skin skin;
  skin.name = "skeleton";
  skin.joints = asset->joint_nodes;
  skin.skeleton = asset->joint_nodes.empty() ? -1 : asset->joint_nodes[0];
  std::vector<float> ibm;
  for (int j = 0; j < s.joint_count(); ++j) {
    const float* p = &s.offset[static_cast<size_t>(j)][0][0];
    ibm.insert(ibm.end(), p, p + 16);
  }
  skin.inverseBindMatrices = append_raw_accessor(m, ibm.data(), ibm.size() * sizeof(float), TINYGLTF_COMPONENT_TYPE_FLOAT,
                                                 TINYGLTF_TYPE_MAT4, static_cast<size_t>(s.joint_count()));
  m.skins.push_back(skin);
  // The images, embedded in the buffer (one texture each, default sampling).
  for (const EncodedImage& e : meshes.images) {
    tinygltf::Image image;
    image.bufferView = append_view(m, e.bytes.data(), e.bytes.size());
    image.mimeType = e.mime_type.empty() ? "image/png" : e.mime_type;
    m.images.push_back(image);
    tinygltf::Texture texture;
    texture.source = static_cast<int>(m.images.size()) - 1;
    m.textures.push_back(texture);
  }
  for (const MeshPrimitive& p : meshes.primitives) {
    if (p.positions.empty() || p.indices.empty()) continue;
    tinygltf::Primitive prim;
    prim.mode = TINYGLTF_MODE_TRIANGLES;
    std::vector<float> values;
    for (const glm::vec3& v : p.positions) values.insert(values.end(), {v.x, v.y, v.z});
    prim.attributes["POSITION"] = append_accessor(m, values, TINYGLTF_TYPE_VEC3, true);  // bounds required
    values.clear();
    for (const glm::vec3& v : p.normals) values.insert(values.end(), {v.x, v.y, v.z});
    if (p.normals.size() == p.positions.size()) prim.attributes["NORMAL"] = append_accessor(m, values, TINYGLTF_TYPE_VEC3, false);
    values.clear();
    for (const glm::vec2& v : p.uvs) values.insert(values.end(), {v.x, v.y});
    if (p.uvs.size() == p.positions.size()) prim.attributes["TEXCOORD_0"] = append_accessor(m, values, TINYGLTF_TYPE_VEC2, false);
    std::vector<std::uint16_t> joints;
    for (const glm::uvec4& j : p.joints)
      for (int k = 0; k < 4; ++k) joints.push_back(static_cast<std::uint16_t>(j[k]));
    values.clear();
    for (const glm::vec4& w : p.weights) values.insert(values.end(), {w.x, w.y, w.z, w.w});
    if (p.joints.size() == p.positions.size() && p.weights.size() == p.positions.size()) {
      prim.attributes["JOINTS_0"] = append_raw_accessor(m, joints.data(), joints.size() * sizeof(std::uint16_t),
                                                        TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT, TINYGLTF_TYPE_VEC4, p.joints.size());
      prim.attributes["WEIGHTS_0"] = append_accessor(m, values, TINYGLTF_TYPE_VEC4, false);
    }
    prim.indices = append_raw_accessor(m, p.indices.data(), p.indices.size() * sizeof(std::uint32_t),
                                       TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT, TINYGLTF_TYPE_SCALAR, p.indices.size());
    tinygltf::Material material;
    material.name = p.name;
    material.pbrMetallicRoughness.baseColorFactor = {p.base_color.r, p.base_color.g, p.base_color.b, p.base_color.a};
    material.pbrMetallicRoughness.metallicFactor = 0.0;
    material.pbrMetallicRoughness.roughnessFactor = 0.8;
    if (p.base_color.a < 1.0f) material.alphaMode = "BLEND";
    if (p.texture >= 0 && static_cast<size_t>(p.texture) < meshes.images.size() && p.uvs.size() == p.positions.size())
      material.pbrMetallicRoughness.baseColorTexture.index = p.texture;
    m.materials.push_back(material);
    prim.material = static_cast<int>(m.materials.size()) - 1;
    tinygltf::Mesh mesh;
    mesh.name = p.name;
    mesh.primitives.push_back(prim);
    m.meshes.push_back(mesh);
    tinygltf::Node node;
    node.name = p.name;
    node.mesh = static_cast<int>(m.meshes.size()) - 1;
    node.skin = 0;
    m.nodes.push_back(node);
    m.scenes[0].nodes.push_back(static_cast<int>(m.nodes.size()) - 1);
  }
  return asset;
}

}  // namespace

// gltf_internal.h says what it writes.
bool write_glb(const tinygltf::Model& m, const fs::path& file) {
  static_assert(std::endian::native == std::endian::little, "the GLB header and chunk words are written as they are in memory");
  using namespace tinygltf;
  JsonDocument output;
  SerializeGltfModel(&m, output);  // everything but buffers and images
  const std::vector<unsigned char>* bin = nullptr;
  if (!m.buffers.empty()) {
    json buffers;
    JsonReserveArray(buffers, m.buffers.size());
    for (size_t i = 0; i < m.buffers.size(); ++i) {
      const Buffer& b = m.buffers[i];
      json buffer;
      if (i == 0 && b.uri.empty()) {  // SerializeGltfBufferBin, without its copy of the bytes
        SerializeNumberProperty("byteLength", b.data.size(), buffer);
        bin = &b.data;
        if (b.name.size()) SerializeStringProperty("name", b.name, buffer);
        if (b.extras.Type() != NULL_TYPE) SerializeValue("extras", b.extras, buffer);
      } else {
        SerializeGltfBuffer(b, buffer);
      }
      JsonPushBack(buffers, std::move(buffer));
    }
    JsonAddMember(output, "buffers", std::move(buffers));
  }
  if (!m.images.empty()) {
    json images;
    JsonReserveArray(images, m.images.size());
    for (const Image& image : m.images) {
      json j;
      SerializeGltfImage(image, image.uri, j);  // every image keeps its URI
      JsonPushBack(images, std::move(j));
    }
    JsonAddMember(output, "images", std::move(images));
  }
  const std::string content = JsonToString(output);
  // The layout of WriteBinaryGltfStream: header, JSON chunk padded with spaces, BIN chunk padded with zeros.
  const size_t bin_size = bin ? bin->size() : 0;
  const uint32_t content_padding = content.size() % 4 == 0 ? 0 : 4 - content.size() % 4;
  const uint32_t bin_padding = bin_size % 4 == 0 ? 0 : 4 - bin_size % 4;
  const auto u32 = [](size_t v) { return static_cast<uint32_t>(v); };
  const uint32_t header[3] = {0x46546C67u /* "glTF" */, 2u,
                              u32(12 + 8 + content.size() + content_padding + (bin_size ? 8 + bin_size + bin_padding : 0))};
  const uint32_t json_chunk[2] = {u32(content.size() + content_padding), 0x4E4F534Au};
  const uint32_t bin_chunk[2] = {u32(bin_size + bin_padding), 0x004E4942u};
  const char spaces[4] = {' ', ' ', ' ', ' '}, zeros[4] = {0, 0, 0, 0};
  std::vector<std::string_view> pieces = {{reinterpret_cast<const char*>(header), sizeof header},
                                          {reinterpret_cast<const char*>(json_chunk), sizeof json_chunk},
                                          content,
                                          {spaces, content_padding}};
  if (bin_size)
    pieces.insert(pieces.end(), {{reinterpret_cast<const char*>(bin_chunk), sizeof bin_chunk},
                                 {reinterpret_cast<const char*>(bin->data()), bin_size},
                                 {zeros, bin_padding}});
  return write_file_checked(file, pieces);
}

Status write_gltf(const Character& target, std::span<const Clip> new_clips, const std::string& out_path) {
  try {
    std::shared_ptr<const GltfAsset> source = std::static_pointer_cast<const GltfAsset>(target.asset);
    // A target read from BVH has no meshes; one read from FBX carries its meshes (read_meshes).
    if (target.format != FileFormat::kGltf || !source) {
      const Result<CharacterMeshes> meshes = read_meshes(target);
      if (!meshes) return meshes.error();
      source = mesh_document(target.skeleton, meshes.value());
    }
    const fs::path out(out_path);
    std::string ext = out.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    const bool binary = ext == ".glb";
    if (!binary && ext != ".gltf") return Error(out_path + ": output must end in .glb or .gltf");
    const fs::path folder = out.has_parent_path() ? out.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return Error(out_path + ": output folder '" + folder.string() + "' does not exist", ErrorCode::kIo);
    for (size_t i = 0; i < new_clips.size(); ++i) check_new_clip(out_path, new_clips[i], i);

    GltfAsset doc = *source;  // a copy: the character stays as it was read
    tinygltf::Model& m = doc.model;
    if (const size_t more = bytes_to_append(m, new_clips, binary); more > 0) {
      if (m.buffers.empty()) m.buffers.emplace_back();
      m.buffers[0].data.reserve(m.buffers[0].data.size() + more);
    }
    for (const Clip& clip : new_clips) {
      tinygltf::Animation anim;
      anim.name = clip.name;
      std::map<std::vector<float>, int> time_by_value;
      for (const Channel& c : clip.channels) {
        int node = -1;
        if (c.target >= 0 && c.target < static_cast<int>(doc.joint_nodes.size())) node = doc.joint_nodes[c.target];
        else if (c.target < 0 && -c.target - 1 < static_cast<int>(doc.ancestor_nodes.size())) node = doc.ancestor_nodes[-c.target - 1];
        if (node < 0) return Error(out_path + ": clip '" + clip.name + "' has a channel on unknown joint " + std::to_string(c.target));
        if (c.times.empty()) continue;
        int input;
        auto it = time_by_value.find(c.times);
        if (it != time_by_value.end()) {
          input = it->second;
        } else {
          input = append_accessor(m, c.times, TINYGLTF_TYPE_SCALAR, true);
          time_by_value.emplace(c.times, input);
        }
        tinygltf::AnimationSampler sm;
        sm.input = input;
        sm.output = append_accessor(m, c.values, c.path == ChannelPath::kRotation ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3, false);
        sm.interpolation = c.interpolation == Interpolation::kStep ? "STEP" : c.interpolation == Interpolation::kCubicSpline ? "CUBICSPLINE" : "LINEAR";
        anim.samplers.push_back(sm);
        tinygltf::AnimationChannel ch;
        ch.sampler = static_cast<int>(anim.samplers.size()) - 1;
        ch.target_node = node;
        ch.target_path = c.path == ChannelPath::kTranslation ? "translation" : c.path == ChannelPath::kRotation ? "rotation" : "scale";
        anim.channels.push_back(ch);
      }
      m.animations.push_back(std::move(anim));
    }

    const std::string stem = out.stem().string();
    ImageFiles image_files;
    if (binary) {
      // One self-contained file: every buffer and the external images move into buffer 0 (images
      // whose file was missing when read keep their reference).
      merge_buffers(m);
      for (auto& image : m.images) {
        if (image.bufferView >= 0 || image.uri.empty() || image.uri.rfind("data:", 0) == 0 || image.image.empty()) continue;
        image.bufferView = append_view(m, image.image.data(), image.image.size());
        if (image.mimeType.empty()) image.mimeType = mime_from_uri(image.uri);
        image.uri.clear();
      }
      if (!m.buffers.empty()) m.buffers[0].uri.clear();
    } else {
      for (size_t b = 0; b < m.buffers.size(); ++b) {
        const std::string name = stem + (b == 0 ? "" : "_" + std::to_string(b)) + ".bin";
        m.buffers[b].uri = encode_uri_name(name);
        image_files.used.insert(name);
      }
      image_files.used.insert(out.filename().string());
    }
    // tinygltf saves each buffer under its URI as given; the file must carry the decoded name.
    std::vector<std::pair<std::string, std::string>> saved_as;  // (URI, file name)
    for (const auto& b : m.buffers)
      if (!binary && b.uri != percent_decode(b.uri)) saved_as.emplace_back(b.uri, percent_decode(b.uri));

    // Everything is written into a fresh temporary folder beside the output, then moved into place
    // file by file, the main file last. Files it replaces are kept in the temporary folder until
    // the end, so a failed move puts every earlier file back as it was.
    std::random_device rd;
    const fs::path temp = folder / ("." + out.filename().string() + ".tmp" + std::to_string(rd()));
    fs::create_directory(temp, ec);
    if (ec) return Error(out_path + ": cannot create a temporary folder beside it: " + ec.message());
    struct Cleanup {
      fs::path dir;
      ~Cleanup() {
        std::error_code e;
        fs::remove_all(dir, e);
      }
    } cleanup{temp};
    // tinygltf does not check its own writes, so whatever it writes is checked here: a .glb is
    // serialised in memory and written by write_file_checked; for a .gltf the .bin files must have
    // their buffers' sizes and the document must parse (a short write truncates it).
    tinygltf::TinyGLTF writer;
    image_files.folder = temp;
    const fs::path main_file = temp / out.filename();
    if (binary) {
      if (!write_glb(m, main_file)) return Error(out_path + ": writing the glTF document failed (disk full?)");
    } else {
      writer.SetImageWriter(copy_image_bytes, &image_files);
      const bool written = writer.WriteGltfSceneToFile(&m, main_file.string(), /*embedImages=*/false,
                                                       /*embedBuffers=*/false, /*prettyPrint=*/true, /*writeBinary=*/false);
      if (!image_files.failed.empty())
        return Error(out_path + ": writing the image file '" + image_files.failed + "' failed (disk full?)");
      bool complete = written;
      for (const auto& b : m.buffers)
        complete = complete && (b.data.empty() || (fs::file_size(temp / b.uri, ec) == b.data.size() && !ec));
      std::string text;
      try {
        if (complete) text = read_file_limited(main_file.string(), UINT64_MAX);
      } catch (const Error&) {
        complete = false;  // reported below, under the output's name
      }
      if (!complete || text.empty() || text.back() != '\n' || !nlohmann::json::accept(text))
        return Error(out_path + ": writing the glTF document failed (disk full?)");
    }
    for (const auto& [uri, name] : saved_as) {
      fs::rename(temp / uri, temp / name, ec);
      if (ec) return Error(out_path + ": cannot name the buffer file '" + name + "': " + ec.message());
    }
    std::vector<fs::path> produced;
    for (const auto& entry : fs::directory_iterator(temp)) produced.push_back(entry.path().filename());
    std::sort(produced.begin(), produced.end());
    std::stable_partition(produced.begin(), produced.end(), [&](const fs::path& p) { return p != out.filename(); });
    const fs::path backups = temp / ".replaced";
    fs::create_directory(backups, ec);
    if (ec) return Error(out_path + ": cannot create a temporary folder: " + ec.message());
    struct Moved {
      fs::path name;
      bool replaced;
    };
    std::vector<Moved> moved;
    const auto undo = [&] {
      std::error_code e;
      for (auto it = moved.rbegin(); it != moved.rend(); ++it) {
        fs::remove(folder / it->name, e);
        if (it->replaced) fs::rename(backups / it->name, folder / it->name, e);
      }
    };
    for (const auto& name : produced) {
      const fs::path destination = folder / name;
      const fs::file_status status = fs::symlink_status(destination, ec);
      const bool replaced = fs::exists(status);
      ec.clear();
      if (fs::is_directory(status)) {
        undo();
        return Error(out_path + ": cannot write '" + name.string() + "': a folder of that name is in the way");
      }
      if (replaced) fs::rename(destination, backups / name, ec);
      if (!ec) fs::rename(temp / name, destination, ec);
      if (ec) {
        const std::string reason = ec.message();
        if (replaced) fs::rename(backups / name, destination, ec);
        undo();
        return Error(out_path + ": cannot move '" + name.string() + "' into place: " + reason);
      }
      moved.push_back({name, replaced});
    }
    return ok_status();
  } catch (const Error& e) {
    return e;
  } catch (const std::exception& e) {
    return Error(out_path + ": " + e.what());
  }
}

}  // namespace chainshift::io
