// glTF 2.0 reader: the document through tinygltf, the skeleton, bind pose and clips by hand, every
// index and count checked before it is used.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <set>

#include <glm/gtc/type_ptr.hpp>

#include "chainshift/io.h"
#include "gltf_internal.h"

namespace chainshift::io {

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) { throw Error(file + ": " + what); }

// Reads accessor elements as floats (normalised integers converted per the glTF spec), checking
// every bound. `components` is the expected component count per element.
std::vector<float> read_floats(const std::string& file, const tinygltf::Model& m, int index, int components,
                               const std::string& element) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size()))
    fail(file, element + ": accessor index " + std::to_string(index) + " out of range");
  const tinygltf::Accessor& a = m.accessors[index];
  const std::string where = element + ": accessor " + std::to_string(index);
  const int have = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  if (have != components)
    fail(file, where + ": has " + std::to_string(have) + " components per element, expected " + std::to_string(components));
  if (a.sparse.isSparse) fail(file, where + ": sparse accessors are not supported here");
  const int csize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  if (csize <= 0) fail(file, where + ": unknown component type " + std::to_string(a.componentType));
  if (a.count > (size_t{1} << 28)) fail(file, where + ": count " + std::to_string(a.count) + " is implausibly large");
  std::vector<float> out(a.count * components, 0.0f);
  if (a.bufferView < 0) return out;  // all zeros, as the spec says
  if (a.bufferView >= static_cast<int>(m.bufferViews.size()))
    fail(file, where + ": bufferView " + std::to_string(a.bufferView) + " out of range");
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  if (v.buffer < 0 || v.buffer >= static_cast<int>(m.buffers.size()))
    fail(file, where + ": bufferView " + std::to_string(a.bufferView) + " names missing buffer " + std::to_string(v.buffer));
  const std::vector<unsigned char>& data = m.buffers[v.buffer].data;
  if (v.byteOffset + v.byteLength > data.size())
    fail(file, where + ": bufferView " + std::to_string(a.bufferView) + " runs past the end of buffer " +
                   std::to_string(v.buffer) + " (" + std::to_string(data.size()) + " bytes)");
  const size_t elem = static_cast<size_t>(csize) * components;
  const size_t stride = v.byteStride ? v.byteStride : elem;
  if (a.count > 0 && a.byteOffset + stride * (a.count - 1) + elem > v.byteLength)
    fail(file, where + ": " + std::to_string(a.count) + " elements run past the end of bufferView " +
                   std::to_string(a.bufferView));
  const unsigned char* base = data.data() + v.byteOffset + a.byteOffset;
  for (size_t i = 0; i < a.count; ++i) {
    const unsigned char* e = base + i * stride;
    for (int c = 0; c < components; ++c) {
      const unsigned char* p = e + static_cast<size_t>(c) * csize;
      float x = 0.0f;
      switch (a.componentType) {
        case TINYGLTF_COMPONENT_TYPE_FLOAT: std::memcpy(&x, p, 4); break;
        case TINYGLTF_COMPONENT_TYPE_BYTE: { int8_t q; std::memcpy(&q, p, 1); x = a.normalized ? std::max(q / 127.0f, -1.0f) : q; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: { uint8_t q; std::memcpy(&q, p, 1); x = a.normalized ? q / 255.0f : q; break; }
        case TINYGLTF_COMPONENT_TYPE_SHORT: { int16_t q; std::memcpy(&q, p, 2); x = a.normalized ? std::max(q / 32767.0f, -1.0f) : q; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: { uint16_t q; std::memcpy(&q, p, 2); x = a.normalized ? q / 65535.0f : q; break; }
        case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: { uint32_t q; std::memcpy(&q, p, 4); x = static_cast<float>(q); break; }
        default: fail(file, where + ": unsupported component type " + std::to_string(a.componentType));
      }
      if (!std::isfinite(x)) fail(file, where + ": element " + std::to_string(i) + " is not a finite number");
      out[i * components + c] = x;
    }
  }
  return out;
}

Transform node_transform(const std::string& file, const tinygltf::Node& n, int index) {
  Transform t;
  if (n.matrix.size() == 16) {
    glm::mat4 m;
    for (int i = 0; i < 16; ++i) glm::value_ptr(m)[i] = static_cast<float>(n.matrix[i]);
    t = Transform::from_matrix(m);
  } else {
    if (n.translation.size() == 3) t.translation = {n.translation[0], n.translation[1], n.translation[2]};
    if (n.rotation.size() == 4) t.rotation = glm::quat(float(n.rotation[3]), float(n.rotation[0]), float(n.rotation[1]), float(n.rotation[2]));
    if (n.scale.size() == 3) t.scale = {n.scale[0], n.scale[1], n.scale[2]};
  }
  const float q = glm::length(t.rotation);
  if (!std::isfinite(q) || !std::isfinite(t.translation.x + t.translation.y + t.translation.z + t.scale.x + t.scale.y + t.scale.z))
    fail(file, "node " + std::to_string(index) + " ('" + n.name + "'): non-finite transform");
  if (q < 1e-6f) fail(file, "node " + std::to_string(index) + " ('" + n.name + "'): zero rotation quaternion");
  t.rotation = t.rotation / q;
  return t;
}

struct NodeGraph {
  std::vector<int> parent;            // -1 for roots
  std::vector<Transform> local;       // default node transforms
  std::vector<glm::mat4> world;       // default world transforms
};

NodeGraph build_graph(const std::string& file, const tinygltf::Model& m) {
  const int n = static_cast<int>(m.nodes.size());
  NodeGraph g;
  g.parent.assign(n, -1);
  g.local.resize(n);
  for (int i = 0; i < n; ++i) {
    g.local[i] = node_transform(file, m.nodes[i], i);
    for (int c : m.nodes[i].children) {
      if (c < 0 || c >= n) fail(file, "node " + std::to_string(i) + ": child index " + std::to_string(c) + " out of range");
      if (c == i) fail(file, "node " + std::to_string(i) + ": is its own child (cycle)");
      if (g.parent[c] != -1) fail(file, "node " + std::to_string(c) + ": has two parents (" + std::to_string(g.parent[c]) + " and " + std::to_string(i) + ")");
      g.parent[c] = i;
    }
  }
  // Cycle check: walking up from any node must reach a root within n steps.
  for (int i = 0; i < n; ++i) {
    int p = i, steps = 0;
    while (p != -1 && steps <= n) p = g.parent[p], ++steps;
    if (p != -1) fail(file, "node " + std::to_string(i) + ": the node hierarchy has a cycle");
  }
  g.world.assign(n, glm::mat4(1.0f));
  std::vector<char> done(n, 0);
  std::function<void(int)> resolve = [&](int i) {
    if (done[i]) return;
    if (g.parent[i] >= 0) resolve(g.parent[i]);
    g.world[i] = (g.parent[i] >= 0 ? g.world[g.parent[i]] : glm::mat4(1.0f)) * g.local[i].matrix();
    done[i] = 1;
  };
  for (int i = 0; i < n; ++i) resolve(i);
  return g;
}

std::vector<int> path_to_root(const NodeGraph& g, int node) {
  std::vector<int> path;  // node first, root last
  for (int p = node; p != -1; p = g.parent[p]) path.push_back(p);
  return path;
}

int pick_skin(const std::string& file, const tinygltf::Model& m, std::vector<std::string>& notes) {
  if (m.skins.empty()) return -1;
  int best = -1;
  size_t best_channels = 0, best_joints = 0;
  for (size_t s = 0; s < m.skins.size(); ++s) {
    const auto& joints = m.skins[s].joints;
    if (joints.empty()) fail(file, "skin " + std::to_string(s) + ": has no joints");
    std::set<int> set;
    for (int j : joints) {
      if (j < 0 || j >= static_cast<int>(m.nodes.size()))
        fail(file, "skin " + std::to_string(s) + ": joint node index " + std::to_string(j) + " out of range");
      if (!set.insert(j).second) fail(file, "skin " + std::to_string(s) + ": node " + std::to_string(j) + " listed twice");
    }
    size_t channels = 0;
    for (const auto& anim : m.animations)
      for (const auto& ch : anim.channels)
        if (set.count(ch.target_node)) ++channels;
    if (best < 0 || channels > best_channels || (channels == best_channels && joints.size() > best_joints)) {
      best = static_cast<int>(s);
      best_channels = channels;
      best_joints = joints.size();
    }
  }
  if (m.skins.size() > 1)
    notes.push_back("file has " + std::to_string(m.skins.size()) + " skins; using skin " + std::to_string(best) +
                    (m.skins[best].name.empty() ? "" : " ('" + m.skins[best].name + "')") + ", whose joints drive " +
                    std::to_string(best_channels) + " animation channels");
  return best;
}

}  // namespace

bool keep_image_bytes(tinygltf::Image* image, int, std::string*, std::string*, int, int, const unsigned char* bytes,
                      int size, void*) {
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->as_is = true;
  return true;
}

Result<Character> read_gltf(const std::string& path) {
  try {
    std::error_code ec;
    if (!std::filesystem::is_regular_file(path, ec)) return Error(path + ": no such file");
    auto asset = std::make_shared<GltfAsset>();
    tinygltf::Model& m = asset->model;
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(keep_image_bytes, nullptr);
    loader.SetStoreOriginalJSONForExtrasAndExtensions(false);
    std::string err, warn;
    const std::string ext = std::filesystem::path(path).extension().string();
    bool ok = false;
    try {
      ok = (ext == ".glb" || ext == ".GLB") ? loader.LoadBinaryFromFile(&m, &err, &warn, path)
                                           : loader.LoadASCIIFromFile(&m, &err, &warn, path);
    } catch (const std::exception& e) {
      return Error(path + ": not a valid glTF document: " + e.what());
    }
    if (!ok) {
      while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
      return Error(path + ": cannot parse glTF: " + (err.empty() ? "unknown error" : err));
    }

    Character ch;
    ch.path = path;
    ch.format = FileFormat::kGltf;
    const NodeGraph g = build_graph(path, m);
    const int skin_index = pick_skin(path, m, ch.notes);
    if (skin_index < 0) return Error(path + ": has no skin, so no skeleton to retarget (a skinned glTF is required)");
    asset->skin = skin_index;
    const tinygltf::Skin& skin = m.skins[skin_index];

    // The skeleton is the skin's joints plus every node on the paths from them up to their lowest
    // common ancestor, so several root joints or a non-joint node between joints still form one tree.
    std::vector<std::vector<int>> paths;
    for (int j : skin.joints) paths.push_back(path_to_root(g, j));
    int lca = -1;
    {
      // Walk from the root end of the first path; keep nodes shared by every path.
      const std::vector<int>& first = paths[0];
      for (size_t depth = 0; depth < first.size(); ++depth) {
        const int candidate = first[first.size() - 1 - depth];
        bool shared = true;
        for (const auto& p : paths)
          if (p.size() <= depth || p[p.size() - 1 - depth] != candidate) shared = false;
        if (!shared) break;
        lca = candidate;
      }
    }
    if (lca < 0) return Error(path + ": skin " + std::to_string(skin_index) + ": its joints lie in separate scene trees");
    std::set<int> members;
    for (const auto& p : paths)
      for (int node : p) {
        members.insert(node);
        if (node == lca) break;
      }
    std::vector<int> order;  // depth-first from the common ancestor, children in file order
    std::vector<int> stack{lca};
    while (!stack.empty()) {
      const int node = stack.back();
      stack.pop_back();
      order.push_back(node);
      const auto& kids = m.nodes[node].children;
      for (auto it = kids.rbegin(); it != kids.rend(); ++it)
        if (members.count(*it)) stack.push_back(*it);
    }
    std::map<int, int> joint_of_node;
    for (size_t i = 0; i < order.size(); ++i) joint_of_node[order[i]] = static_cast<int>(i);
    asset->joint_nodes = order;
    for (int p = g.parent[lca]; p != -1; p = g.parent[p]) asset->ancestor_nodes.insert(asset->ancestor_nodes.begin(), p);

    Skeleton& s = ch.skeleton;
    const int n = static_cast<int>(order.size());
    s.names.resize(n);
    s.parents.resize(n);
    s.node_local.resize(n);
    s.deforms.assign(n, 0);
    s.end_site.assign(n, 0);
    s.has_meshes = !m.meshes.empty();
    for (int i = 0; i < n; ++i) {
      const int node = order[i];
      s.names[i] = m.nodes[node].name.empty() ? "node" + std::to_string(node) : m.nodes[node].name;
      s.parents[i] = i == 0 ? -1 : joint_of_node.at(g.parent[node]);
      s.node_local[i] = g.local[node];
    }
    for (int a : asset->ancestor_nodes) {
      s.ancestors.push_back({m.nodes[a].name, g.local[a]});
      s.ancestor_world = s.ancestor_world * g.local[a].matrix();
    }

    // Bind pose. Inverse bind matrices are in world space or in the skinned mesh node's space
    // (CesiumMan, RobotExpressive); take the reading that puts the joints nearest their node positions.
    std::vector<glm::mat4> bind(n);
    std::vector<char> has_ibm(n, 0);
    if (skin.inverseBindMatrices >= 0) {
      const std::vector<float> ibm = read_floats(path, m, skin.inverseBindMatrices, 16, "skin " + std::to_string(skin_index) + " inverseBindMatrices");
      if (ibm.size() / 16 < skin.joints.size())
        return Error(path + ": skin " + std::to_string(skin_index) + ": " + std::to_string(ibm.size() / 16) +
                     " inverse bind matrices for " + std::to_string(skin.joints.size()) + " joints");
      std::vector<glm::mat4> world_reading(skin.joints.size());
      for (size_t k = 0; k < skin.joints.size(); ++k) {
        glm::mat4 om = glm::make_mat4(ibm.data() + 16 * k);
        if (std::abs(glm::determinant(om)) < 1e-12f)
          return Error(path + ": skin " + std::to_string(skin_index) + ": inverse bind matrix of joint '" +
                       m.nodes[skin.joints[k]].name + "' is singular");
        world_reading[k] = glm::inverse(om);
      }
      glm::mat4 mesh_world(1.0f);
      bool mesh_found = false;
      for (size_t i = 0; i < m.nodes.size() && !mesh_found; ++i)
        if (m.nodes[i].skin == skin_index && m.nodes[i].mesh >= 0) mesh_world = g.world[i], mesh_found = true;
      double err_world = 0, err_mesh = 0;
      for (size_t k = 0; k < skin.joints.size(); ++k) {
        const glm::vec3 node_pos(g.world[skin.joints[k]][3]);
        err_world += glm::length(glm::vec3(world_reading[k][3]) - node_pos);
        err_mesh += glm::length(glm::vec3((mesh_world * world_reading[k])[3]) - node_pos);
      }
      const bool mesh_space = mesh_found && err_mesh < err_world;
      if (mesh_space) ch.notes.push_back("inverse bind matrices read in the skinned mesh node's space");
      for (size_t k = 0; k < skin.joints.size(); ++k) {
        const int i = joint_of_node.at(skin.joints[k]);
        bind[i] = mesh_space ? mesh_world * world_reading[k] : world_reading[k];
        has_ibm[i] = 1;
      }
    }
    for (int i = 0; i < n; ++i)
      if (!has_ibm[i]) bind[i] = (i == 0 ? s.ancestor_world : bind[s.parents[i]]) * s.node_local[i].matrix();
    s.bind_world = bind;
    s.offset.resize(n);
    s.rest_local.resize(n);
    for (int i = 0; i < n; ++i) {
      s.offset[i] = glm::inverse(bind[i]);
      const glm::mat4 parent = i == 0 ? s.ancestor_world : bind[s.parents[i]];
      s.rest_local[i] = Transform::from_matrix(glm::inverse(parent) * bind[i]);
    }

    // Deforming joints: weighted vertices in any skin that lists them, or a mesh node below them.
    for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
      const tinygltf::Node& node = m.nodes[ni];
      if (node.mesh < 0) continue;
      if (node.mesh >= static_cast<int>(m.meshes.size()))
        return Error(path + ": node " + std::to_string(ni) + ": mesh index " + std::to_string(node.mesh) + " out of range");
      if (node.skin >= static_cast<int>(m.skins.size()))
        return Error(path + ": node " + std::to_string(ni) + ": skin index " + std::to_string(node.skin) + " out of range");
      if (node.skin >= 0) {
        const auto& sj = m.skins[node.skin].joints;
        for (const auto& prim : m.meshes[node.mesh].primitives) {
          for (int set = 0;; ++set) {
            auto ji = prim.attributes.find("JOINTS_" + std::to_string(set));
            auto wi = prim.attributes.find("WEIGHTS_" + std::to_string(set));
            if (ji == prim.attributes.end() || wi == prim.attributes.end()) break;
            const std::string elem = "mesh " + std::to_string(node.mesh) + " JOINTS_" + std::to_string(set);
            const std::vector<float> jv = read_floats(path, m, ji->second, 4, elem);
            const std::vector<float> wv = read_floats(path, m, wi->second, 4, "mesh " + std::to_string(node.mesh) + " WEIGHTS_" + std::to_string(set));
            if (jv.size() != wv.size()) return Error(path + ": " + elem + ": joint and weight counts differ");
            for (size_t v = 0; v < jv.size(); ++v) {
              if (wv[v] <= 0.0f) continue;
              const size_t k = static_cast<size_t>(jv[v]);
              if (jv[v] < 0 || k >= sj.size())
                return Error(path + ": " + elem + ": joint index " + std::to_string(k) + " out of range for skin " + std::to_string(node.skin));
              auto it = joint_of_node.find(sj[k]);
              if (it != joint_of_node.end()) s.deforms[it->second] = 1;
            }
          }
        }
      } else {
        for (int p = g.parent[ni]; p != -1; p = g.parent[p]) {
          auto it = joint_of_node.find(p);
          if (it != joint_of_node.end()) {
            s.deforms[it->second] = 1;
            break;
          }
        }
      }
    }

    // Clips.
    std::map<int, int> ancestor_of_node;
    for (size_t a = 0; a < asset->ancestor_nodes.size(); ++a) ancestor_of_node[asset->ancestor_nodes[a]] = static_cast<int>(a);
    for (size_t ai = 0; ai < m.animations.size(); ++ai) {
      const tinygltf::Animation& anim = m.animations[ai];
      Clip clip;
      clip.name = anim.name.empty() ? "animation_" + std::to_string(ai) : anim.name;
      std::vector<float> all_times;
      for (size_t ci = 0; ci < anim.channels.size(); ++ci) {
        const tinygltf::AnimationChannel& c = anim.channels[ci];
        const std::string elem = "animation " + std::to_string(ai) + " ('" + anim.name + "') channel " + std::to_string(ci);
        if (c.sampler < 0 || c.sampler >= static_cast<int>(anim.samplers.size()))
          return Error(path + ": " + elem + ": sampler index " + std::to_string(c.sampler) + " out of range");
        if (c.target_node < 0 || c.target_node >= static_cast<int>(m.nodes.size()))
          return Error(path + ": " + elem + ": target node " + std::to_string(c.target_node) + " out of range");
        const tinygltf::AnimationSampler& sm = anim.samplers[c.sampler];
        Channel out;
        if (c.target_path == "translation") out.path = ChannelPath::kTranslation;
        else if (c.target_path == "rotation") out.path = ChannelPath::kRotation;
        else if (c.target_path == "scale") out.path = ChannelPath::kScale;
        else if (c.target_path == "weights") out.path = ChannelPath::kScale;  // only its times are used below
        else return Error(path + ": " + elem + ": unknown target path '" + c.target_path + "'");
        if (sm.interpolation == "STEP") out.interpolation = Interpolation::kStep;
        else if (sm.interpolation == "CUBICSPLINE") out.interpolation = Interpolation::kCubicSpline;
        else if (sm.interpolation == "LINEAR" || sm.interpolation.empty()) out.interpolation = Interpolation::kLinear;
        else return Error(path + ": " + elem + ": unknown interpolation '" + sm.interpolation + "'");
        out.times = read_floats(path, m, sm.input, 1, elem + " input");
        if (out.times.empty()) return Error(path + ": " + elem + ": sampler has no keys");
        for (size_t k = 1; k < out.times.size(); ++k)
          if (!(out.times[k] > out.times[k - 1]))
            return Error(path + ": " + elem + ": key times are not strictly increasing at key " + std::to_string(k));
        all_times.insert(all_times.end(), out.times.begin(), out.times.end());
        const auto joint = joint_of_node.find(c.target_node);
        const auto anc = ancestor_of_node.find(c.target_node);
        if (c.target_path == "weights" || (joint == joint_of_node.end() && anc == ancestor_of_node.end()))
          continue;  // kept in the asset for export; does not drive the skeleton
        out.target = joint != joint_of_node.end() ? joint->second : -anc->second - 1;
        out.values = read_floats(path, m, sm.output, out.components(), elem + " output");
        const size_t per_key = static_cast<size_t>(out.components()) * (out.interpolation == Interpolation::kCubicSpline ? 3 : 1);
        if (out.values.size() != out.times.size() * per_key)
          return Error(path + ": " + elem + ": " + std::to_string(out.values.size() / per_key) + " output values for " +
                       std::to_string(out.times.size()) + " key times");
        clip.channels.push_back(std::move(out));
      }
      std::sort(all_times.begin(), all_times.end());
      for (float t : all_times)
        if (clip.frame_times.empty() || t - clip.frame_times.back() > 1e-6f) clip.frame_times.push_back(t);
      clip.duration = clip.frame_times.empty() ? 0.0f : clip.frame_times.back();
      ch.clips.push_back(std::move(clip));
    }
    s.validate(path);
    ch.asset = std::shared_ptr<const void>(asset, asset.get());
    return ch;
  } catch (const Error& e) {
    return e;
  } catch (const std::exception& e) {
    return Error(path + ": " + e.what());
  }
}

Result<Character> load_character(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".gltf" || ext == ".glb") return read_gltf(path);
  if (ext == ".bvh") return read_bvh(path);
  return Error(path + ": unknown file type '" + ext + "' (expected .gltf, .glb or .bvh)");
}

}  // namespace chainshift::io
