// FBX reader through assimp (Debian's libassimp-dev): the file is checked (size, header, version)
// before assimp parses it, assimp builds its scene with pivots folded into the nodes, then the
// skeleton, the bind pose from the skin clusters and every take are taken from that scene and
// brought to the engine's convention (metres, +Y up) by a change of basis.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <limits>
#include <map>
#include <set>
#include <string_view>
#include <vector>

#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/material.h>
#include <assimp/metadata.h>
#include <assimp/scene.h>
#include <glm/gtc/type_ptr.hpp>
#include <zlib.h>

#include "chainshift/io.h"
#include "fbx_internal.h"
#include "io_util.h"

namespace chainshift::io {

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) { throw Error(file + ": " + what); }

constexpr std::string_view kBinaryMagic("Kaydara FBX Binary  \0", 21);

glm::dmat4 to_glm(const aiMatrix4x4& m) {
  glm::dmat4 out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[c][r] = m[r][c];  // assimp is row-major, glm column-major
  return out;
}

bool finite(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}

bool ends_with_end(const std::string& name) {
  if (name.size() < 3) return false;
  std::string tail = name.substr(name.size() - 3);
  std::transform(tail.begin(), tail.end(), tail.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return tail == "end";
}

// A metadata entry as a number (assimp stores the FBX global settings as int32, float or double).
bool metadata_number(const aiMetadata* meta, const char* key, double& out) {
  if (!meta) return false;
  for (unsigned i = 0; i < meta->mNumProperties; ++i) {
    if (std::strcmp(meta->mKeys[i].C_Str(), key) != 0) continue;
    const aiMetadataEntry& e = meta->mValues[i];
    if (!e.mData) return false;
    switch (e.mType) {
      case AI_BOOL: out = *static_cast<const bool*>(e.mData) ? 1.0 : 0.0; return true;
      case AI_INT32: out = *static_cast<const int32_t*>(e.mData); return true;
      case AI_UINT64: out = static_cast<double>(*static_cast<const uint64_t*>(e.mData)); return true;
      case AI_FLOAT: out = *static_cast<const float*>(e.mData); return true;
      case AI_DOUBLE: out = *static_cast<const double*>(e.mData); return true;
      default: return false;
    }
  }
  return false;
}

std::string metadata_string(const aiMetadata* meta, const char* key) {
  if (!meta) return {};
  for (unsigned i = 0; i < meta->mNumProperties; ++i)
    if (std::strcmp(meta->mKeys[i].C_Str(), key) == 0 && meta->mValues[i].mType == AI_AISTRING && meta->mValues[i].mData)
      return static_cast<const aiString*>(meta->mValues[i].mData)->C_Str();
  return {};
}

std::string format_number(double v) {
  char buffer[32];
  std::snprintf(buffer, sizeof buffer, "%.6g", v);
  return buffer;
}

}  // namespace

namespace fbx_detail {

Header check_header(const std::string& file, std::string_view bytes) {
  Header h;
  if (bytes.size() >= kBinaryMagic.size() && bytes.substr(0, kBinaryMagic.size()) == kBinaryMagic) {
    h.binary = true;
    if (bytes.size() < 27) fail(file, "FBX header: the file has " + std::to_string(bytes.size()) + " bytes, fewer than the 27-byte binary header (truncated)");
    uint32_t version = 0;
    std::memcpy(&version, bytes.data() + 23, 4);
    h.version = static_cast<int>(version);
  } else {
    // ASCII FBX: a text file whose header block names the version ("FBXVersion: 7400"); exporters
    // start it with a "; FBX 7.4.0 project file" comment.
    const std::string_view head = bytes.substr(0, std::min<size_t>(bytes.size(), 64 * 1024));
    if (head.find('\0') != std::string_view::npos || head.find("FBXHeaderExtension") == std::string_view::npos)
      fail(file, "not an FBX file (neither the binary header 'Kaydara FBX Binary' nor an ASCII FBX header block)");
    const size_t at = head.find("FBXVersion:");
    if (at != std::string_view::npos) {
      size_t p = at + 11;
      while (p < head.size() && (head[p] == ' ' || head[p] == '\t')) ++p;
      int v = 0, digits = 0;
      while (p < head.size() && std::isdigit(static_cast<unsigned char>(head[p])) && digits < 9) v = v * 10 + (head[p++] - '0'), ++digits;
      h.version = digits ? v : 0;
    }
  }
  if (h.version != 0 && (h.version < 7000 || h.version >= 8000))
    fail(file, "FBX version " + std::to_string(h.version) + ": only FBX 7.x (7000-7999) is read");
  return h;
}

namespace {

// Adds one curve's key values to the scan.
template <class T>
void add_curve(const std::string& file, const T* v, size_t n, KeyScan& scan, double max_keys) {
  ++scan.arrays;
  scan.values += n;
  double keys = static_cast<double>(n);
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(static_cast<double>(v[i])))
      fail(file, "animation curve " + std::to_string(scan.arrays) + ": key value " + std::to_string(i) + " is not a finite number");
    if (i > 0) keys += std::abs(static_cast<double>(v[i]) - static_cast<double>(v[i - 1])) / 180.0;
  }
  scan.keys += keys;
  if (scan.keys > max_keys)
    fail_limit(file,
               "animation curve " + std::to_string(scan.arrays) +
                   ": the keys of the curves so far, with assimp's split of rotation jumps into 180-degree steps (assimp issue "
                   "4395 hangs on a key of 8e17 degrees)",
               static_cast<uint64_t>(std::min(scan.keys, 1.8e19)), static_cast<uint64_t>(max_keys), "max_total_keys");
}

// ASCII: "KeyValueFloat: *N {\n a: v,v,v...\n}".
void scan_ascii(const std::string& file, std::string_view b, KeyScan& scan, double max_keys) {
  constexpr std::string_view kKey = "KeyValueFloat:";
  std::vector<double> values;
  for (size_t at = b.find(kKey); at != std::string_view::npos; at = b.find(kKey, at + kKey.size())) {
    const size_t open = b.find('{', at), close = open == std::string_view::npos ? open : b.find('}', open);
    if (close == std::string_view::npos) return;
    const size_t a = b.find("a:", open);
    if (a == std::string_view::npos || a > close) continue;
    values.clear();
    const char* p = b.data() + a + 2;
    const char* end = b.data() + close;
    while (p < end) {
      while (p < end && (*p == ' ' || *p == '\t' || *p == '\r' || *p == '\n' || *p == ',')) ++p;
      if (p >= end) break;
      double v = 0.0;
      const auto r = std::from_chars(p, end, v);
      if (r.ec == std::errc::result_out_of_range) {
        values.push_back(std::numeric_limits<double>::infinity());
        p = r.ptr;
      } else if (r.ec != std::errc()) {
        while (p < end && *p != ',') ++p;  // not a number: assimp's parser decides
      } else {
        values.push_back(v);
        p = r.ptr;
      }
    }
    add_curve(file, values.data(), values.size(), scan, max_keys);
  }
}

// Binary: the node tree (FBX 7.5 and later: 64-bit record offsets), KeyValueFloat's float or double
// array, raw or zlib-compressed.
struct BinaryScan {
  const std::string& file;
  std::string_view b;
  bool wide;
  KeyScan& scan;
  double max_keys;
  std::vector<unsigned char> inflated;

  template <class U>
  bool read(size_t at, U& v) const {
    if (at > b.size() || b.size() - at < sizeof(U)) return false;
    std::memcpy(&v, b.data() + at, sizeof(U));
    return true;
  }
  void array(size_t at, size_t end) {
    char type = 0;
    uint32_t count = 0, encoding = 0, stored = 0;
    if (!read(at, type) || (type != 'f' && type != 'd') || !read(at + 1, count) || !read(at + 5, encoding) || !read(at + 9, stored))
      return;
    const size_t size = type == 'f' ? 4 : 8, data = at + 13;
    if (data > end || end - data < stored || static_cast<uint64_t>(count) * size > b.size() * 1024ull) return;
    const size_t bytes = static_cast<size_t>(count) * size;
    inflated.resize(bytes);
    if (encoding == 0) {
      if (stored != bytes) return;
      std::memcpy(inflated.data(), b.data() + data, bytes);
    } else if (encoding == 1) {
      uLongf out = static_cast<uLongf>(bytes);
      if (uncompress(inflated.data(), &out, reinterpret_cast<const Bytef*>(b.data() + data), stored) != Z_OK || out != bytes) return;
    } else {
      return;
    }
    if (type == 'f') {
      std::vector<float> v(count);
      std::memcpy(v.data(), inflated.data(), bytes);
      add_curve(file, v.data(), v.size(), scan, max_keys);
    } else {
      std::vector<double> v(count);
      std::memcpy(v.data(), inflated.data(), bytes);
      add_curve(file, v.data(), v.size(), scan, max_keys);
    }
  }
  void nodes(size_t at, size_t end, int depth) {
    const size_t head = wide ? 25 : 13;
    while (at < end && depth < 256) {
      uint64_t next = 0, props = 0, props_bytes = 0;
      uint8_t name = 0;
      if (wide) {
        if (!read(at, next) || !read(at + 8, props) || !read(at + 16, props_bytes) || !read(at + 24, name)) return;
      } else {
        uint32_t n32 = 0, p32 = 0, l32 = 0;
        if (!read(at, n32) || !read(at + 4, p32) || !read(at + 8, l32) || !read(at + 12, name)) return;
        next = n32, props = p32, props_bytes = l32;
      }
      if (next == 0) return;  // the null record closing a list
      if (next <= at || next > end || head + name > next - at) return;
      const size_t first_prop = at + head + name;
      if (props_bytes > next - first_prop) return;
      if (props > 0 && b.substr(at + head, name) == "KeyValueFloat") array(first_prop, first_prop + props_bytes);
      if (first_prop + props_bytes < next) nodes(first_prop + props_bytes, next, depth + 1);
      at = next;
    }
  }
};

}  // namespace

KeyScan scan_key_values(const std::string& file, std::string_view bytes, const Header& header, double max_keys) {
  KeyScan scan;
  if (header.binary) {
    BinaryScan walk{file, bytes, header.version >= 7500, scan, max_keys, {}};
    walk.nodes(27, bytes.size(), 0);
  } else {
    scan_ascii(file, bytes, scan, max_keys);
  }
  return scan;
}

glm::dmat3 axis_basis(int up_axis, int up_sign, int coord_axis, int coord_sign) {
  // Rows: engine X = the file's signed coord axis, Y = its signed up axis, Z = X x Y.
  glm::dvec3 x(0.0), y(0.0);
  x[coord_axis] = coord_sign;
  y[up_axis] = up_sign;
  const glm::dvec3 z = glm::cross(x, y);
  return glm::transpose(glm::dmat3(x, y, z));
}

}  // namespace fbx_detail

namespace {

struct FlatNode {
  const aiNode* node = nullptr;
  int parent = -1;
  glm::dmat4 local{1.0};
  glm::dmat4 world{1.0};
  std::string name;
};

// The change of basis C = s R from the file's axes and units to the engine's (metres, +Y up,
// right-handed). R takes the file's CoordAxis to +X and UpAxis to +Y; +Z is their cross product.
// FrontAxisSign is not used: writers disagree on it (Blender 3.4 writes FrontAxis +Y both for its
// Y-up export, where characters face +Z, and for its Z-up export, where they face -Y), and a
// right-handed frame needs only two axes. Every local and world matrix M becomes C M C^-1, so positions become C p
// and the hierarchy stays consistent; joint translations come out in metres.
struct Basis {
  glm::dmat3 rotation{1.0};  // R (orthonormal, possibly a reflection for a left-handed file)
  double scale = 1.0;        // s: metres per file unit

  glm::dmat4 apply(const glm::dmat4& m) const {
    glm::dmat4 c(rotation * scale), c_inv(glm::transpose(rotation) / scale);
    c[3][3] = 1.0;
    c_inv[3][3] = 1.0;
    return c * m * c_inv;
  }
  glm::dvec3 point(const glm::dvec3& p) const { return rotation * p * scale; }
  glm::dquat quat(const glm::dquat& q) const {
    return glm::normalize(glm::quat_cast(rotation * glm::mat3_cast(q) * glm::transpose(rotation)));
  }
  glm::dvec3 scale_vector(const glm::dvec3& v) const {  // R is a signed permutation: scales permute
    glm::dvec3 out(0.0);
    for (int row = 0; row < 3; ++row)
      for (int col = 0; col < 3; ++col)
        if (rotation[col][row] != 0.0) out[row] = v[col];
    return out;
  }
};

Transform to_transform(const glm::dmat4& m) { return Transform::from_matrix(glm::mat4(m)); }

class FbxBuilder {
 public:
  // `folder`: the model's folder, where external textures are looked for (empty: read from memory,
  // embedded textures only).
  FbxBuilder(const std::string& file, const aiScene& scene, const LoadOptions& options, std::filesystem::path folder = {})
      : file_(file), scene_(scene), limits_(options.limits), allow_outside_(options.allow_outside_uris), folder_(std::move(folder)) {}

  Character build(const fbx_detail::Header& header) {
    Character ch;
    ch.path = file_;
    ch.format = FileFormat::kFbx;
    flatten();
    read_basis(ch.notes);
    if (header.version) ch.notes.insert(ch.notes.begin(), std::string("FBX ") + (header.binary ? "binary" : "ASCII") +
                                                              " version " + std::to_string(header.version));
    collect_bones();
    choose_joints(ch.notes);
    build_skeleton(ch.skeleton);
    build_clips(ch);
    ch.skeleton.validate(file_);
    build_meshes(ch);
    return ch;
  }

 private:
  void flatten() {
    std::vector<std::pair<const aiNode*, int>> stack{{scene_.mRootNode, -1}};
    std::vector<size_t> depth;
    while (!stack.empty()) {
      auto [node, parent] = stack.back();
      stack.pop_back();
      if (nodes_.size() >= limits_.max_joints) fail_limit(file_, "the node count", nodes_.size() + 1, limits_.max_joints, "max_joints");
      const size_t d = parent < 0 ? 0 : depth[parent] + 1;
      if (d > limits_.max_depth)
        fail_limit(file_, "node '" + std::string(node->mName.C_Str()) + "': the hierarchy depth", d, limits_.max_depth, "max_depth");
      FlatNode f;
      f.node = node;
      f.parent = parent;
      f.name = node->mName.C_Str();
      f.local = to_glm(node->mTransformation);
      if (!finite(f.local)) fail(file_, "node '" + f.name + "': its transform is not finite");
      f.world = parent < 0 ? f.local : nodes_[parent].world * f.local;
      const int index = static_cast<int>(nodes_.size());
      nodes_.push_back(f);
      depth.push_back(d);
      // Bones and meshes may share a name (a mesh object named after the bone it hangs from): a
      // cluster or a channel names the mesh-less node; among equals, the first.
      if (const auto it = by_name_.find(f.name); it == by_name_.end()) by_name_.emplace(f.name, index);
      else if (nodes_[it->second].node->mNumMeshes > 0 && node->mNumMeshes == 0) it->second = index;
      for (unsigned c = node->mNumChildren; c-- > 0;)
        if (node->mChildren[c]) stack.push_back({node->mChildren[c], index});
    }
  }

  void read_basis(std::vector<std::string>& notes) {
    const aiMetadata* meta = scene_.mMetaData;
    double up = 1, up_sign = 1, front = 2, front_sign = 1, coord = 0, coord_sign = 1, unit = 1;
    const bool has_axes = metadata_number(meta, "UpAxis", up) && metadata_number(meta, "FrontAxis", front) &&
                          metadata_number(meta, "CoordAxis", coord);
    metadata_number(meta, "UpAxisSign", up_sign);
    metadata_number(meta, "FrontAxisSign", front_sign);
    metadata_number(meta, "CoordAxisSign", coord_sign);
    const bool has_unit = metadata_number(meta, "UnitScaleFactor", unit);
    const auto axis_ok = [](double a) { return a == 0 || a == 1 || a == 2; };
    const auto sign_ok = [](double s) { return s == 1 || s == -1; };
    if (!has_axes) {
      notes.push_back("the file's global settings name no axes; +Y up, +Z front assumed");
      up = 1, front = 2, coord = 0, up_sign = front_sign = coord_sign = 1;
    }
    if (!axis_ok(up) || !axis_ok(front) || !axis_ok(coord) || up == front || up == coord || front == coord || !sign_ok(up_sign) ||
        !sign_ok(front_sign) || !sign_ok(coord_sign))
      fail(file_, "GlobalSettings: the axes (UpAxis " + format_number(up) + " sign " + format_number(up_sign) + ", FrontAxis " +
                      format_number(front) + " sign " + format_number(front_sign) + ", CoordAxis " + format_number(coord) +
                      " sign " + format_number(coord_sign) + ") do not form a coordinate system");
    if (!has_unit) notes.push_back("the file's global settings give no UnitScaleFactor; centimetres assumed (the FBX default)");
    if (!std::isfinite(unit) || unit <= 0.0 || unit > 1e9)
      fail(file_, "GlobalSettings: UnitScaleFactor " + format_number(unit) + " is not a positive length in centimetres");
    basis_.rotation = fbx_detail::axis_basis(int(up), int(up_sign), int(coord), int(coord_sign));
    basis_.scale = unit / 100.0;
    static const char* kAxis[] = {"X", "Y", "Z"};
    notes.push_back(std::string("FBX axes: up ") + (up_sign > 0 ? "+" : "-") + kAxis[int(up)] + ", coord " +
                    (coord_sign > 0 ? "+" : "-") + kAxis[int(coord)] + " (front " + (front_sign > 0 ? "+" : "-") + kAxis[int(front)] +
                    " as written, not used); units: 1 file unit = " + format_number(unit) +
                    " cm; converted to metres, +Y up, right-handed");
  }

  void collect_bones() {
    // assimp's offset matrix is TransformLink^-1 * Transform, Transform being the mesh's world matrix
    // at bind time, which assimp does not expose. It is the mesh node's transform under its parents'
    // bind poses: a mesh parented to a bone whose node pose is not its bind pose (RobotExpressive's
    // parts) is placed by that bone's bind pose. So meshes are resolved parent-first: a mesh waits
    // until every clustered bone above it has its bind pose (from a mesh resolved before it).
    std::vector<unsigned> pending;
    for (unsigned mi = 0; mi < scene_.mNumMeshes; ++mi)
      if (scene_.mMeshes[mi]) pending.push_back(mi);
    std::set<int> clustered;
    for (unsigned mi : pending)
      for (unsigned bi = 0; bi < scene_.mMeshes[mi]->mNumBones; ++bi)
        if (const aiBone* bone = scene_.mMeshes[mi]->mBones[bi]) {
          const auto it = by_name_.find(bone->mName.C_Str());
          if (it == by_name_.end())
            fail(file_, "mesh '" + std::string(scene_.mMeshes[mi]->mName.C_Str()) + "': skin cluster of bone '" + bone->mName.C_Str() +
                            "' names no node");
          clustered.insert(it->second);
        }
    while (!pending.empty()) {
      bool progress = false;
      for (size_t k = 0; k < pending.size();) {
        const unsigned mi = pending[k];
        int mesh_node = -1;
        for (size_t n = 0; n < nodes_.size() && mesh_node < 0; ++n)
          for (unsigned m = 0; m < nodes_[n].node->mNumMeshes; ++m)
            if (nodes_[n].node->mMeshes[m] == mi) mesh_node = static_cast<int>(n);
        glm::dmat4 mesh_world(1.0);
        bool ready = true;
        if (mesh_node >= 0) {
          std::vector<int> chain;  // mesh node, then up to the first clustered bone or the root
          int p = mesh_node;
          for (; p != -1 && !clustered.count(p); p = nodes_[p].parent) chain.push_back(p);
          if (p != -1 && !bones_[p].has_bind) ready = false;
          if (ready) {
            mesh_world = p != -1 ? bones_[p].bind_world : glm::dmat4(1.0);
            for (auto it = chain.rbegin(); it != chain.rend(); ++it) mesh_world = mesh_world * nodes_[*it].local;
          }
        }
        if (!ready) {
          ++k;
          continue;
        }
        bind_mesh_bones(*scene_.mMeshes[mi], mesh_world);
        mesh_world_[mi] = mesh_world;
        pending.erase(pending.begin() + static_cast<std::ptrdiff_t>(k));
        progress = true;
      }
      if (!progress) {  // bones above meshes that no resolved mesh binds: use the node world as it is
        const unsigned mi = pending.front();
        int mesh_node = -1;
        for (size_t n = 0; n < nodes_.size() && mesh_node < 0; ++n)
          for (unsigned m = 0; m < nodes_[n].node->mNumMeshes; ++m)
            if (nodes_[n].node->mMeshes[m] == mi) mesh_node = static_cast<int>(n);
        mesh_world_[mi] = mesh_node >= 0 ? nodes_[mesh_node].world : glm::dmat4(1.0);
        bind_mesh_bones(*scene_.mMeshes[mi], mesh_world_[mi]);
        pending.erase(pending.begin());
      }
    }
  }

  void bind_mesh_bones(const aiMesh& mesh, const glm::dmat4& mesh_world) {
    for (unsigned bi = 0; bi < mesh.mNumBones; ++bi) {
      const aiBone* bone = mesh.mBones[bi];
      if (!bone) continue;
      const std::string name = bone->mName.C_Str();
      const int node = by_name_.at(name);
      const glm::dmat4 offset = to_glm(bone->mOffsetMatrix);
      if (!finite(offset) || std::abs(glm::determinant(offset)) < 1e-18)
        fail(file_, "bone '" + name + "': its cluster matrix (inverse bind) is singular or not finite");
      Bone& b = bones_[node];
      bool weighted = false;
      for (unsigned w = 0; w < bone->mNumWeights && !weighted; ++w) weighted = bone->mWeights[w].mWeight > 0.0f;
      b.weighted = b.weighted || weighted;
      if (b.has_bind) continue;  // the first mesh that lists a bone gives its bind pose
      b.bind_world = mesh_world * glm::inverse(offset);
      b.has_bind = true;
    }
  }

  // The skeleton: the skinned bones (or, in a clip-only file, the animated nodes) plus the nodes on
  // the paths up to their lowest common ancestor, plus every mesh-less node below those (end bones,
  // helper bones without a cluster).
  void choose_joints(std::vector<std::string>& notes) {
    std::set<int> seeds;
    for (const auto& [node, bone] : bones_) seeds.insert(node);
    if (seeds.empty()) {
      for (unsigned a = 0; a < scene_.mNumAnimations; ++a) {
        const aiAnimation* anim = scene_.mAnimations[a];
        if (!anim) continue;
        for (unsigned c = 0; c < anim->mNumChannels; ++c) {
          if (!anim->mChannels[c]) continue;
          const auto it = by_name_.find(anim->mChannels[c]->mNodeName.C_Str());
          if (it != by_name_.end() && it->second != 0) seeds.insert(it->second);
        }
      }
      if (seeds.empty()) fail(file_, "has no skinned mesh and no animated node, so no skeleton to retarget");
      // An animated FBX Null (Blender's armature object, a 3ds Max dummy) above the bones stays an
      // ancestor node, as in a skinned file, unless the file animates nothing else.
      std::set<int> limbs;
      for (int n : seeds) {
        double is_null = 0;
        if (!metadata_number(nodes_[n].node->mMetaData, "IsNull", is_null) || is_null == 0) limbs.insert(n);
      }
      if (!limbs.empty()) seeds = limbs;
      notes.push_back("no skin clusters: the skeleton is the animated nodes (a clip file)");
    }
    std::vector<std::vector<int>> paths;
    for (int s : seeds) {
      std::vector<int> p;
      for (int n = s; n != -1; n = nodes_[n].parent) p.push_back(n);
      if (p.size() >= 2) paths.push_back(p);  // p.back() is the scene's root node, never a joint
    }
    if (paths.empty()) fail(file_, "the only skinned or animated node is the scene's root node");
    // Several skeletons side by side under the scene root: the one with the most seeds (bones or
    // animated nodes), ties to the first.
    std::map<int, size_t> per_top;
    for (const auto& p : paths) ++per_top[p[p.size() - 2]];
    if (per_top.size() > 1) {
      int best = -1;
      for (const auto& [top, count] : per_top)
        if (best < 0 || count > per_top[best]) best = top;
      notes.push_back(std::to_string(per_top.size()) + " separate node trees hold skinned or animated nodes; using the one under '" +
                      nodes_[best].name + "' (" + std::to_string(per_top[best]) + " of them)");
      std::erase_if(paths, [&](const std::vector<int>& p) { return p[p.size() - 2] != best; });
    }
    const int lca = lowest_common_ancestor(paths, 1);  // depth 0 is the scene's root node, never a joint
    std::set<int> members;
    for (const auto& p : paths)
      for (int n : p) {
        members.insert(n);
        if (n == lca) break;
      }
    // Depth-first from the LCA in file order; below a member, mesh-less nodes join as well.
    std::vector<int> stack{lca};
    while (!stack.empty()) {
      const int n = stack.back();
      stack.pop_back();
      joint_of_node_[n] = static_cast<int>(order_.size());
      order_.push_back(n);
      const aiNode* node = nodes_[n].node;
      std::vector<int> kids;
      for (unsigned c = 0; c < node->mNumChildren; ++c) {
        const int child = child_index(n, c);
        if (child < 0) continue;
        if (members.count(child) || (!bones_.count(child) && node_is_bone_like(child))) kids.push_back(child);
      }
      for (auto it = kids.rbegin(); it != kids.rend(); ++it) stack.push_back(*it);
    }
    for (int p = nodes_[lca].parent; p != -1; p = nodes_[p].parent) ancestors_.insert(ancestors_.begin(), p);
  }

  // Flat index of node n's c-th child (flatten() pushed children in order, so search by pointer).
  int child_index(int n, unsigned c) const {
    const aiNode* child = nodes_[n].node->mChildren[c];
    if (!child) return -1;
    if (child_cache_.empty()) {
      for (size_t i = 0; i < nodes_.size(); ++i) child_cache_[nodes_[i].node] = static_cast<int>(i);
    }
    const auto it = child_cache_.find(child);
    return it == child_cache_.end() ? -1 : it->second;
  }

  // A node with no mesh in itself or below it: a bone without a cluster (end bones, twist helpers).
  bool node_is_bone_like(int n) const {
    std::vector<const aiNode*> stack{nodes_[n].node};
    while (!stack.empty()) {
      const aiNode* node = stack.back();
      stack.pop_back();
      if (node->mNumMeshes > 0) return false;
      for (unsigned c = 0; c < node->mNumChildren; ++c)
        if (node->mChildren[c]) stack.push_back(node->mChildren[c]);
    }
    return true;
  }

  void build_skeleton(Skeleton& s) {
    const int n = static_cast<int>(order_.size());
    resize_joint_tables(s, order_.size());
    s.has_meshes = scene_.mNumMeshes > 0;
    glm::dmat4 ancestor_world(1.0);
    for (int a : ancestors_) {
      s.ancestors.push_back({nodes_[a].name, to_transform(basis_.apply(nodes_[a].local))});
      ancestor_world = ancestor_world * basis_.apply(nodes_[a].local);
      ancestor_of_node_[a] = static_cast<int>(s.ancestors.size()) - 1;
    }
    s.ancestor_world = glm::mat4(ancestor_world);
    std::vector<glm::dmat4> bind(n);
    for (int i = 0; i < n; ++i) {
      const int node = order_[i];
      s.names[i] = nodes_[node].name.empty() ? "node" + std::to_string(node) : nodes_[node].name;
      s.parents[i] = i == 0 ? -1 : joint_of_node_.at(nodes_[node].parent);
      const glm::dmat4 local = basis_.apply(nodes_[node].local);
      s.node_local[i] = to_transform(local);
      const auto bone = bones_.find(node);
      // Rest means bind: a clustered bone's bind matrix from its cluster; others follow their parent.
      if (bone != bones_.end() && bone->second.has_bind) bind[i] = basis_.apply(bone->second.bind_world);
      else bind[i] = (i == 0 ? ancestor_world : bind[s.parents[i]]) * local;
      if (bone != bones_.end() && bone->second.weighted) s.deforms[i] = 1;
    }
    for (int i = 0; i < n; ++i) {
      s.bind_world[i] = glm::mat4(bind[i]);
      s.offset[i] = glm::mat4(glm::inverse(bind[i]));
      const glm::dmat4 parent = i == 0 ? ancestor_world : bind[s.parents[i]];
      s.rest_local[i] = to_transform(glm::inverse(parent) * bind[i]);
    }
    // A mesh node hanging below a joint (a rigid attachment) makes that joint deforming; end bones
    // are leaves without a cluster named "..._end" / "...End" (Blender's leaf bones, Mixamo's
    // HeadTop_End).
    for (size_t node = 0; node < nodes_.size(); ++node) {
      if (nodes_[node].node->mNumMeshes == 0 || joint_of_node_.count(static_cast<int>(node))) continue;
      for (int p = nodes_[node].parent; p != -1; p = nodes_[p].parent)
        if (const auto it = joint_of_node_.find(p); it != joint_of_node_.end()) {
          s.deforms[it->second] = 1;
          break;
        }
    }
    std::vector<int> child_count(n, 0);
    for (int i = 1; i < n; ++i) ++child_count[s.parents[i]];
    for (int i = 1; i < n; ++i)
      if (child_count[i] == 0 && !bones_.count(order_[i]) && ends_with_end(s.names[i])) s.end_site[i] = 1;
    if (!s.has_meshes)
      for (int i = 0; i < n; ++i) s.deforms[i] = s.end_site[i] ? 0 : 1;
  }

  void build_clips(Character& ch) {
    size_t total_keys = 0;
    for (unsigned ai = 0; ai < scene_.mNumAnimations; ++ai) {
      const aiAnimation* anim = scene_.mAnimations[ai];
      if (!anim) continue;
      Clip clip;
      clip.name = anim->mName.C_Str();
      if (clip.name.rfind("AnimStack::", 0) == 0) clip.name = clip.name.substr(11);
      if (clip.name.empty()) clip.name = "take_" + std::to_string(ai);
      for (int k = 2; ch.find_clip(clip.name) >= 0 && !clip.name.empty(); ++k) clip.name = std::string(anim->mName.C_Str()) + "." + std::to_string(k);
      const std::string where = "take " + std::to_string(ai) + " ('" + clip.name + "')";
      if (anim->mNumChannels > limits_.max_channels)
        fail_limit(file_, where + ": the channel count", anim->mNumChannels, limits_.max_channels, "max_channels");
      double tps = anim->mTicksPerSecond;
      if (!(tps > 0.0) || !std::isfinite(tps)) {
        tps = 30.0;
        ch.notes.push_back(where + ": no ticks per second given; 30 assumed");
      }
      std::vector<float> all_times;
      size_t dropped = 0;
      for (unsigned c = 0; c < anim->mNumChannels; ++c) {
        const aiNodeAnim* na = anim->mChannels[c];
        if (!na) continue;
        const auto it = by_name_.find(na->mNodeName.C_Str());
        if (it == by_name_.end()) continue;
        const auto joint = joint_of_node_.find(it->second);
        const auto anc = ancestor_of_node_.find(it->second);
        if (joint == joint_of_node_.end() && anc == ancestor_of_node_.end()) continue;  // drives no joint
        const int target = joint != joint_of_node_.end() ? joint->second : -anc->second - 1;
        const std::string elem = where + " channel of node '" + std::string(na->mNodeName.C_Str()) + "'";
        for (size_t keys : {size_t(na->mNumPositionKeys), size_t(na->mNumRotationKeys), size_t(na->mNumScalingKeys)}) {
          if (keys > limits_.max_frames) fail_limit(file_, elem + ": the key count", keys, limits_.max_frames, "max_frames");
          total_keys += keys;
        }
        if (total_keys > limits_.max_total_keys)
          fail_limit(file_, "the key count over all takes", total_keys, limits_.max_total_keys, "max_total_keys");
        const auto add = [&](ChannelPath path, unsigned count, auto key_at) {
          if (count == 0) return;
          Channel out;
          out.target = target;
          out.path = path;
          out.interpolation = Interpolation::kLinear;
          for (unsigned k = 0; k < count; ++k) {
            const auto [ticks, value] = key_at(k);
            const double t = ticks / tps;
            if (!std::isfinite(t)) fail(file_, elem + ": key " + std::to_string(k) + " has a non-finite time");
            if (!out.times.empty() && !(static_cast<float>(t) > out.times.back())) {
              ++dropped;  // assimp merges curves by time; a repeated time keeps its first key
              continue;
            }
            for (double v : value)
              if (!std::isfinite(v)) fail(file_, elem + ": key " + std::to_string(k) + " is not a finite number");
            out.times.push_back(static_cast<float>(t));
            out.values.insert(out.values.end(), value.begin(), value.end());
          }
          all_times.insert(all_times.end(), out.times.begin(), out.times.end());
          clip.channels.push_back(std::move(out));
        };
        add(ChannelPath::kTranslation, na->mNumPositionKeys, [&](unsigned k) {
          const aiVector3D& v = na->mPositionKeys[k].mValue;
          const glm::dvec3 p = basis_.point({v.x, v.y, v.z});
          return std::pair{na->mPositionKeys[k].mTime, std::vector<float>{float(p.x), float(p.y), float(p.z)}};
        });
        add(ChannelPath::kRotation, na->mNumRotationKeys, [&](unsigned k) {
          const aiQuaternion& q = na->mRotationKeys[k].mValue;
          const double norm = std::sqrt(double(q.w) * q.w + double(q.x) * q.x + double(q.y) * q.y + double(q.z) * q.z);
          if (!(norm > 1e-6)) fail(file_, elem + ": rotation key " + std::to_string(k) + " is a zero quaternion");
          const glm::dquat r = basis_.quat(glm::dquat(q.w / norm, q.x / norm, q.y / norm, q.z / norm));
          return std::pair{na->mRotationKeys[k].mTime, std::vector<float>{float(r.x), float(r.y), float(r.z), float(r.w)}};
        });
        add(ChannelPath::kScale, na->mNumScalingKeys, [&](unsigned k) {
          const aiVector3D& v = na->mScalingKeys[k].mValue;
          const glm::dvec3 sc = basis_.scale_vector({v.x, v.y, v.z});
          return std::pair{na->mScalingKeys[k].mTime, std::vector<float>{float(sc.x), float(sc.y), float(sc.z)}};
        });
      }
      std::sort(all_times.begin(), all_times.end());
      for (float t : all_times)
        if (clip.frame_times.empty() || t - clip.frame_times.back() > 1e-6f) clip.frame_times.push_back(t);
      clip.duration = clip.frame_times.empty() ? 0.0f : clip.frame_times.back();
      if (clip.frame_times.size() > limits_.max_frames)
        fail_limit(file_, where + ": the frame count", clip.frame_times.size(), limits_.max_frames, "max_frames");
      if (clip.duration > limits_.max_duration_s)
        fail(file_, where + ": the duration is " + std::to_string(clip.duration) + " s, over the limit of " +
                        std::to_string(limits_.max_duration_s) + " s (LoadLimits::max_duration_s)");
      if (clip.channels.empty()) {
        ch.notes.push_back(where + ": animates no joint of the skeleton; skipped");
        continue;
      }
      if (dropped) ch.notes.push_back(where + ": " + std::to_string(dropped) + " keys at repeated times dropped");
      ch.clips.push_back(std::move(clip));
    }
  }

  int node_of_mesh(unsigned mi) const {
    for (size_t n = 0; n < nodes_.size(); ++n)
      for (unsigned m = 0; m < nodes_[n].node->mNumMeshes; ++m)
        if (nodes_[n].node->mMeshes[m] == mi) return static_cast<int>(n);
    return -1;
  }

  // The triangle meshes in the bind pose's world space (io::read_meshes' form), kept in the
  // character's asset so that a glTF written for this target carries them (write_gltf) and the
  // renderers draw them. A mesh is skinned by its clusters (the four largest weights per vertex,
  // renormalised); a mesh without clusters, or a vertex without weights, follows the nearest joint
  // above the mesh node (the root when there is none). Polygons are split into fans; points and
  // lines are skipped. Materials give their diffuse colour and opacity, and their base colour
  // (or diffuse) texture: embedded in the file (Mixamo's "FBX with embedded media"), or a PNG or JPEG
  // file in the model's folder (base_texture).
  void build_meshes(Character& ch) {
    auto asset = std::make_shared<FbxAsset>();
    std::map<std::string, int> textures;  // by the material's texture path
    for (unsigned mi = 0; mi < scene_.mNumMeshes; ++mi) {
      const aiMesh* mesh = scene_.mMeshes[mi];
      if (!mesh || !mesh->HasPositions() || mesh->mNumVertices == 0) continue;
      const int mesh_node = node_of_mesh(mi);
      const auto at = mesh_world_.find(mi);
      const glm::dmat4 world = at != mesh_world_.end() ? at->second : mesh_node >= 0 ? nodes_[mesh_node].world : glm::dmat4(1.0);
      const glm::dmat3 normal_matrix = basis_.rotation * glm::transpose(glm::inverse(glm::dmat3(world)));
      const bool flip = glm::determinant(basis_.rotation) * glm::determinant(glm::dmat3(world)) < 0.0;
      int rigid = 0;
      for (int p = mesh_node; p != -1; p = nodes_[p].parent)
        if (const auto it = joint_of_node_.find(p); it != joint_of_node_.end()) {
          rigid = it->second;
          break;
        }
      MeshPrimitive prim;
      prim.name = std::string(mesh->mName.C_Str()) + "/0";
      const unsigned nv = mesh->mNumVertices;
      prim.positions.resize(nv);
      prim.normals.assign(nv, glm::vec3(0.0f));
      for (unsigned v = 0; v < nv; ++v) {
        const aiVector3D& q = mesh->mVertices[v];
        prim.positions[v] = glm::vec3(basis_.point(glm::dvec3(world * glm::dvec4(q.x, q.y, q.z, 1.0))));
        if (mesh->HasNormals()) {
          const aiVector3D& n = mesh->mNormals[v];
          const glm::dvec3 m = normal_matrix * glm::dvec3(n.x, n.y, n.z);
          if (glm::length(m) > 0.0) prim.normals[v] = glm::vec3(glm::normalize(m));
        }
      }
      if (mesh->HasTextureCoords(0)) {
        prim.uvs.resize(nv);
        for (unsigned v = 0; v < nv; ++v) prim.uvs[v] = {mesh->mTextureCoords[0][v].x, 1.0f - mesh->mTextureCoords[0][v].y};
      }
      for (unsigned f = 0; f < mesh->mNumFaces; ++f) {
        const aiFace& face = mesh->mFaces[f];
        for (unsigned k = 1; k + 1 < face.mNumIndices; ++k) {
          const unsigned a = face.mIndices[0], b = face.mIndices[k], c = face.mIndices[k + 1];
          if (a >= nv || b >= nv || c >= nv) fail(file_, "mesh '" + std::string(mesh->mName.C_Str()) + "': a face index is out of range");
          if (flip) prim.indices.insert(prim.indices.end(), {a, c, b});
          else prim.indices.insert(prim.indices.end(), {a, b, c});
        }
      }
      if (prim.indices.empty()) continue;
      if (!mesh->HasNormals()) {  // area-weighted face normals
        for (size_t t = 0; t + 2 < prim.indices.size(); t += 3) {
          const glm::vec3 &a = prim.positions[prim.indices[t]], &b = prim.positions[prim.indices[t + 1]], &c = prim.positions[prim.indices[t + 2]];
          const glm::vec3 n = glm::cross(b - a, c - a);
          for (int k = 0; k < 3; ++k) prim.normals[prim.indices[t + k]] += n;
        }
        for (glm::vec3& n : prim.normals) n = glm::length(n) > 0.0f ? glm::normalize(n) : glm::vec3(0, 1, 0);
      }
      std::vector<std::vector<std::pair<float, int>>> influences(nv);
      for (unsigned bi = 0; bi < mesh->mNumBones; ++bi) {
        const aiBone* bone = mesh->mBones[bi];
        if (!bone) continue;
        const auto node = by_name_.find(bone->mName.C_Str());
        if (node == by_name_.end()) continue;
        const auto joint = joint_of_node_.find(node->second);
        if (joint == joint_of_node_.end()) continue;
        for (unsigned w = 0; w < bone->mNumWeights; ++w) {
          const aiVertexWeight& vw = bone->mWeights[w];
          if (vw.mVertexId < nv && vw.mWeight > 0.0f && std::isfinite(vw.mWeight)) influences[vw.mVertexId].push_back({vw.mWeight, joint->second});
        }
      }
      prim.joints.resize(nv);
      prim.weights.resize(nv);
      for (unsigned v = 0; v < nv; ++v) {
        auto& in = influences[v];
        std::sort(in.begin(), in.end(), [](const auto& x, const auto& y) { return x.first > y.first || (x.first == y.first && x.second < y.second); });
        if (in.size() > 4) in.resize(4);
        float total = 0.0f;
        for (const auto& [w, j] : in) total += w;
        glm::uvec4 js(static_cast<unsigned>(rigid), 0, 0, 0);
        glm::vec4 ws(1.0f, 0.0f, 0.0f, 0.0f);
        if (total > 0.0f) {
          ws = glm::vec4(0.0f);
          for (size_t k = 0; k < in.size(); ++k) js[static_cast<int>(k)] = static_cast<unsigned>(in[k].second), ws[static_cast<int>(k)] = in[k].first / total;
        }
        prim.joints[v] = js;
        prim.weights[v] = ws;
      }
      if (mesh->mMaterialIndex < scene_.mNumMaterials && scene_.mMaterials[mesh->mMaterialIndex]) {
        const aiMaterial* mat = scene_.mMaterials[mesh->mMaterialIndex];
        aiColor4D diffuse;
        if (mat->Get(AI_MATKEY_COLOR_DIFFUSE, diffuse) == AI_SUCCESS)
          prim.base_color = glm::clamp(glm::vec4(diffuse.r, diffuse.g, diffuse.b, 1.0f), 0.0f, 1.0f);
        float opacity = 1.0f;
        if (mat->Get(AI_MATKEY_OPACITY, opacity) == AI_SUCCESS && std::isfinite(opacity)) prim.base_color.a = std::clamp(opacity, 0.0f, 1.0f);
        if (!prim.uvs.empty()) prim.texture = base_texture(*mat, textures, asset->meshes.images);
      }
      asset->meshes.primitives.push_back(std::move(prim));
    }
    ch.asset = std::move(asset);
  }

  // The material's base colour texture as an index into `images` (added once per path), or -1: an
  // embedded PNG or JPEG, else a file in the model's folder, by its relative path when that stays
  // inside the folder (or anywhere under LoadOptions::allow_outside_uris), else by its file name
  // there (FBX files often keep the absolute path of the machine they were made on). Raw texel
  // arrays, other formats and missing files are left out (the material's colour stands).
  int base_texture(const aiMaterial& mat, std::map<std::string, int>& known, std::vector<EncodedImage>& images) const {
    aiString path;
    if (mat.GetTexture(aiTextureType_BASE_COLOR, 0, &path) != AI_SUCCESS && mat.GetTexture(aiTextureType_DIFFUSE, 0, &path) != AI_SUCCESS)
      return -1;
    const std::string key = path.C_Str();
    if (key.empty()) return -1;
    if (const auto it = known.find(key); it != known.end()) return it->second;
    int& index = known[key] = -1;
    std::string bytes;
    if (const aiTexture* t = scene_.GetEmbeddedTexture(key.c_str())) {
      if (t->mHeight != 0 || !t->pcData || t->mWidth == 0) return -1;  // raw texels, or nothing
      if (t->mWidth > limits_.max_buffer_bytes) fail_limit(file_, "embedded texture '" + key + "': its size in bytes", t->mWidth, limits_.max_buffer_bytes, "max_buffer_bytes");
      bytes.assign(reinterpret_cast<const char*>(t->pcData), t->mWidth);
    } else if (!folder_.empty()) {
      std::string name = key;
      std::replace(name.begin(), name.end(), '\\', '/');
      std::vector<std::filesystem::path> candidates;
      const std::filesystem::path relative(name);
      if (!relative.is_absolute() && name.find(':') == std::string::npos) candidates.push_back(folder_ / relative);
      if (allow_outside_ && relative.is_absolute()) candidates.push_back(relative);
      if (relative.has_filename()) candidates.push_back(folder_ / relative.filename());
      for (const auto& c : candidates) {
        std::error_code ec;
        if (!std::filesystem::is_regular_file(c, ec)) continue;
        if (!allow_outside_ && !resolves_inside(std::filesystem::weakly_canonical(folder_, ec), c)) continue;
        bytes = read_file_limited(c.string(), limits_.max_buffer_bytes);
        break;
      }
    }
    const bool png = bytes.size() >= 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1a\n") == 0;
    const bool jpeg = bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == 0xFF && static_cast<unsigned char>(bytes[1]) == 0xD8 &&
                      static_cast<unsigned char>(bytes[2]) == 0xFF;
    if (!png && !jpeg) return -1;
    EncodedImage image;
    image.mime_type = png ? "image/png" : "image/jpeg";
    image.bytes.assign(bytes.begin(), bytes.end());
    images.push_back(std::move(image));
    index = static_cast<int>(images.size()) - 1;
    return index;
  }

  struct Bone {
    glm::dmat4 bind_world{1.0};  // file space
    bool has_bind = false;
    bool weighted = false;
  };

  const std::string& file_;
  const aiScene& scene_;
  const LoadLimits& limits_;
  bool allow_outside_ = false;
  std::filesystem::path folder_;
  std::vector<FlatNode> nodes_;
  std::map<std::string, int> by_name_;
  std::map<int, Bone> bones_;
  std::map<unsigned, glm::dmat4> mesh_world_;  // per mesh: its node's world matrix at bind time (file space)
  std::vector<int> order_;
  std::map<int, int> joint_of_node_;
  std::vector<int> ancestors_;
  std::map<int, int> ancestor_of_node_;
  mutable std::map<const aiNode*, int> child_cache_;
  Basis basis_;
};

}  // namespace

namespace {

Result<Character> read_fbx_in(std::string_view bytes, const std::string& name, const LoadOptions& options,
                              const std::filesystem::path& folder) {
  return guarded_result(name, [&]() -> Result<Character> {
    if (bytes.size() > options.limits.max_file_bytes)
      fail_limit(name, "the file size in bytes", bytes.size(), options.limits.max_file_bytes, "max_file_bytes");
    if (bytes.empty()) fail(name, "the file is empty");
    const fbx_detail::Header header = fbx_detail::check_header(name, bytes);
    fbx_detail::scan_key_values(name, bytes, header, static_cast<double>(options.limits.max_total_keys));
    Assimp::Importer importer;
    // Pivots, pre/post-rotations and offsets folded into each node's transform and its animation
    // keys (no $AssimpFbx$ helper nodes); bones kept even without weights; nothing else read.
    importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_PRESERVE_PIVOTS, false);
    importer.SetPropertyBool(AI_CONFIG_IMPORT_REMOVE_EMPTY_BONES, false);
    importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_TEXTURES, true);  // embedded textures
    importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_CAMERAS, false);
    importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_READ_LIGHTS, false);
    importer.SetPropertyBool(AI_CONFIG_IMPORT_FBX_OPTIMIZE_EMPTY_ANIMATION_CURVES, false);
    const aiScene* scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), 0, "fbx");
    if (!scene) {
      std::string err = importer.GetErrorString();
      while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
      fail(name, "cannot read the FBX file: " + (err.empty() ? std::string("unknown error") : err));
    }
    const std::string format = metadata_string(scene->mMetaData, "SourceAsset_Format");
    if (!format.empty() && format.find("FBX") == std::string::npos)
      fail(name, "not an FBX file (assimp read it as '" + format + "')");
    if (!scene->mRootNode) fail(name, "the FBX scene has no root node");
    return FbxBuilder(name, *scene, options, folder).build(header);
  });
}

}  // namespace

Result<Character> read_fbx_bytes(std::string_view bytes, const std::string& name, const LoadOptions& options) {
  return read_fbx_in(bytes, name, options, {});
}

Result<Character> read_fbx(const std::string& path, const LoadOptions& options) {
  return guarded_result(path, [&]() -> Result<Character> {
    std::filesystem::path folder = std::filesystem::path(path).parent_path();
    if (folder.empty()) folder = ".";
    return read_fbx_in(read_file_limited(path, options.limits.max_file_bytes), path, options, folder);
  });
}

}  // namespace chainshift::io
