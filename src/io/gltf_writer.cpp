// glTF writer: the original document untouched plus new animations appended to buffer 0.
#define TINYGLTF_IMPLEMENTATION


#include <tiny_gltf.h>
#undef TINYGLTF_IMPLEMENTATION

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>

#include "chainshift/io.h"
#include "gltf_internal.h"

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

bool copy_image_bytes(const std::string* basepath, const std::string* filename, const tinygltf::Image* image, bool,
                      std::string* out_uri, void*) {
  if (image->uri.rfind("data:", 0) == 0) return false;  // keep the data URI as it was
  std::ofstream out(fs::path(*basepath) / *filename, std::ios::binary);
  out.write(reinterpret_cast<const char*>(image->image.data()), static_cast<std::streamsize>(image->image.size()));
  *out_uri = *filename;
  return static_cast<bool>(out);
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

}  // namespace

Status write_gltf(const Character& target, std::span<const Clip> new_clips, const std::string& out_path) {
  try {
    std::shared_ptr<const GltfAsset> source = std::static_pointer_cast<const GltfAsset>(target.asset);
    if (target.format != FileFormat::kGltf || !source) source = skeleton_document(target.skeleton);
    GltfAsset doc = *source;  // a copy: the character stays as it was read
    tinygltf::Model& m = doc.model;
    const fs::path out(out_path);
    std::string ext = out.extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    const bool binary = ext == ".glb";
    if (!binary && ext != ".gltf") return Error(out_path + ": output must end in .glb or .gltf");

    for (const Clip& clip : new_clips) {
      tinygltf::Animation anim;
      anim.name = clip.name;
      std::map<const std::vector<float>*, int> time_accessor;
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
    if (binary) {
      // One self-contained file: external images move into buffer 0.
      for (auto& image : m.images) {
        if (image.bufferView >= 0 || image.uri.empty() || image.uri.rfind("data:", 0) == 0) continue;
        image.bufferView = append_view(m, image.image.data(), image.image.size());
        if (image.mimeType.empty()) image.mimeType = mime_from_uri(image.uri);
        image.uri.clear();
      }
    }
    for (size_t b = 0; b < m.buffers.size(); ++b) {
      if (binary && b == 0) m.buffers[b].uri.clear();
      else m.buffers[b].uri = stem + (b == 0 ? "" : "_" + std::to_string(b)) + ".bin";
    }

    // Write everything into a fresh temporary folder beside the output, then rename file by file,
    // the main file last, so no reader ever sees a half-written output.
    const fs::path folder = out.has_parent_path() ? out.parent_path() : fs::path(".");
    std::error_code ec;
    if (!fs::is_directory(folder, ec)) return Error(out_path + ": output folder '" + folder.string() + "' does not exist");
    std::random_device rd;
    const fs::path temp = folder / ("." + out.filename().string() + ".tmp" + std::to_string(rd()));
    fs::create_directory(temp, ec);
    if (ec) return Error(out_path + ": cannot create a temporary folder: " + ec.message());
    struct Cleanup {
      fs::path dir;
      ~Cleanup() {
        std::error_code e;
        fs::remove_all(dir, e);
      }
    } cleanup{temp};
    tinygltf::TinyGLTF writer;
    writer.SetImageWriter(copy_image_bytes, nullptr);
    if (!writer.WriteGltfSceneToFile(&m, (temp / out.filename()).string(), /*embedImages=*/false,
                                     /*embedBuffers=*/false, /*prettyPrint=*/!binary, /*writeBinary=*/binary))
      return Error(out_path + ": writing the glTF document failed");
    std::vector<fs::path> produced;
    for (const auto& entry : fs::directory_iterator(temp)) produced.push_back(entry.path());
    std::stable_partition(produced.begin(), produced.end(), [&](const fs::path& p) { return p.filename() != out.filename(); });
    for (const auto& p : produced) {
      fs::rename(p, folder / p.filename(), ec);
      if (ec) return Error(out_path + ": cannot move '" + p.filename().string() + "' into place: " + ec.message());
    }
    return ok_status();
  } catch (const Error& e) {
    return e;
  } catch (const std::exception& e) {
    return Error(out_path + ": " + e.what());
  }
}

}  // namespace chainshift::io
