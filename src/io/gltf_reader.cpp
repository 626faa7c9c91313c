// glTF 2.0 reader: the container and the JSON checked by hand, the document through tinygltf, then
// every index, count and byte range checked before the skeleton, bind pose and clips are built.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <map>
#include <set>

#include <glm/gtc/type_ptr.hpp>
#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "fbx_internal.h"
#include "gltf_internal.h"
#include "io_util.h"

namespace chainshift::io {

namespace {

[[noreturn]] void fail(const std::string& file, const std::string& what) { throw Error(file + ": " + what); }

std::string str(size_t v) { return std::to_string(v); }

uint32_t le32(const std::string& b, size_t at) {
  uint32_t v = 0;
  std::memcpy(&v, b.data() + at, 4);
  return v;
}

constexpr uint32_t kChunkJson = 0x4E4F534A;  // "JSON"
constexpr uint32_t kChunkBin = 0x004E4942;   // "BIN\0"
constexpr int kMaxGlbChunks = 64;            // JSON, BIN and room for extension chunks

// The GLB container (glTF 2.0 §4.4): header, then a JSON chunk and at most one BIN chunk read by
// tinygltf. Checked here because tinygltf trusts the BIN chunk's length field by 8 bytes too much.
// `read(at, n)` gives the file's bytes [at, at + n): the check runs on the file before its body is
// read (only the header and the chunk headers), and again on the bytes read. Returns the JSON
// chunk's position and length.
template <class ReadAt>
std::pair<size_t, size_t> check_glb(const std::string& file, uint64_t file_size, const LoadLimits& limits, ReadAt read) {
  const std::string header = read(0, 12);
  if (header.size() < 12)
    fail(file, "GLB header: the file has " + str(file_size) + " bytes, fewer than the 12-byte header (truncated or not a GLB file)");
  if (header.compare(0, 4, "glTF") != 0) fail(file, "GLB header: bad magic (the file does not start with 'glTF')");
  if (le32(header, 4) != 2) fail(file, "GLB header: container version " + std::to_string(le32(header, 4)) + ", expected 2");
  const size_t length = le32(header, 8);
  if (length > file_size)
    fail(file, "GLB header: length field says " + str(length) + " bytes but the file has " + str(file_size) + " (truncated)");
  if (length < file_size)
    fail(file, "GLB header: length field says " + str(length) + " bytes but the file has " + str(file_size) +
                   " (corrupt length or trailing data)");
  std::pair<size_t, size_t> json{0, 0};
  size_t at = 12;
  for (int chunk = 0; at < length; ++chunk) {
    const std::string name = "GLB chunk " + std::to_string(chunk);
    if (chunk == kMaxGlbChunks) fail(file, name + ": more than " + std::to_string(kMaxGlbChunks) + " chunks");
    if (length - at < 8) fail(file, name + ": its 8-byte header at byte " + str(at) + " runs past the end of the file (truncated)");
    const std::string chunk_header = read(at, 8);
    if (chunk_header.size() < 8) fail(file, name + ": its header at byte " + str(at) + " cannot be read (truncated)");
    const size_t chunk_length = le32(chunk_header, 0), type = le32(chunk_header, 4);
    if (chunk_length > length - at - 8)
      fail(file, name + ": length " + str(chunk_length) + " at byte " + str(at) + " runs past the end of the file (truncated)");
    if (chunk == 0) {
      if (type != kChunkJson) fail(file, name + ": the first chunk must be the JSON chunk");
      if (chunk_length == 0) fail(file, name + ": the JSON chunk is empty");
      json = {at + 8, chunk_length};
    } else if (chunk == 1) {
      if (type != kChunkBin) fail(file, name + ": the second chunk must be a BIN chunk (other chunk types are not supported)");
      if (chunk_length % 4 != 0) fail(file, name + ": BIN chunk length " + str(chunk_length) + " is not a multiple of 4");
      if (chunk_length > limits.max_buffer_bytes)
        fail_limit(file, name + ": the BIN chunk's length in bytes", chunk_length, limits.max_buffer_bytes, "max_buffer_bytes");
    }
    at += 8 + chunk_length;
  }
  if (json.second == 0) fail(file, "GLB: no JSON chunk (truncated)");
  return json;
}

// Refuses any JSON string longer than the data-URI limit before the document is parsed, block by
// block as the file is read: a 500 MB data URI is refused once its first max_data_uri_bytes are
// read, without being parsed, copied or decoded.
class StringLengthScan {
 public:
  StringLengthScan(std::string file, uint64_t max_string) : file_(std::move(file)), max_(max_string) {}

  // The bytes that follow those already fed (memchr for the quotes and backslashes: data URIs hold
  // neither, so a long one is crossed at memory speed).
  void feed(const char* p, size_t n) {
    const uint64_t base = pos_;
    pos_ += n;
    size_t i = 0;
    if (in_string_ && escape_ && n > 0) escape_ = false, i = 1;
    const char* quote = nullptr;  // the next quote at or after i, kept while i has not passed it (linear time)
    bool searched = false;        // quote == nullptr after a search: no quote in the rest of the block
    while (i < n) {
      if (!in_string_) {
        const void* q = std::memchr(p + i, '"', n - i);
        if (!q) break;
        i = static_cast<size_t>(static_cast<const char*>(q) - p) + 1;
        in_string_ = true;
        start_ = base + i;
        continue;
      }
      if (!searched || (quote && quote < p + i)) {
        quote = static_cast<const char*>(std::memchr(p + i, '"', n - i));
        searched = true;
      }
      const size_t limit = quote ? static_cast<size_t>(quote - p) : n;
      const auto* backslash = static_cast<const char*>(std::memchr(p + i, '\\', limit - i));
      if (backslash) {  // skip the escaped character, which may be the next block's first
        i = static_cast<size_t>(backslash - p) + 2;
        if (i > n) escape_ = true;
        continue;
      }
      if (!quote) break;
      in_string_ = false;
      check(base + limit - start_);
      i = limit + 1;
    }
    if (in_string_) check(pos_ - start_);
  }

 private:
  void check(uint64_t length) const {
    if (length > max_)
      fail_limit(file_, "JSON: the length in bytes of the string at byte " + std::to_string(start_ - 1) + " (a data URI?)" +
                            (in_string_ ? " (at least)" : ""),
                 length, max_, "max_data_uri_bytes");
  }
  std::string file_;
  uint64_t max_;
  uint64_t pos_ = 0, start_ = 0;
  bool in_string_ = false, escape_ = false;
};

constexpr size_t kMaxJsonDepth = 256;

// Walks the JSON once without building it, to report syntax errors and overflowing numbers (1e999)
// with the element they sit in, and to refuse nesting deep enough to overflow tinygltf's recursive
// parser.
class JsonChecker : public nlohmann::json_sax<nlohmann::json> {
 public:
  std::string problem;

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(false); }
  bool key(string_t& k) override {
    stack_.back().key = k;
    return true;
  }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_array() override { return close(); }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) override {
    std::string what = e.what();
    if (const size_t bracket = what.find("] "); what.rfind("[json.exception", 0) == 0 && bracket != std::string::npos)
      what = what.substr(bracket + 2);
    problem = where() + what;
    return false;
  }

 private:
  struct Level {
    bool array;
    size_t index = 0;
    std::string key;
  };
  std::vector<Level> stack_;

  bool value() {
    if (stack_.empty()) return true;
    if (stack_.back().array) ++stack_.back().index;
    else stack_.back().key.clear();
    return true;
  }
  bool open(bool array) {
    if (stack_.size() >= kMaxJsonDepth) {
      problem = where() + "nested deeper than " + str(kMaxJsonDepth) + " levels";
      return false;
    }
    stack_.push_back({array, 0, {}});
    return true;
  }
  bool close() {
    stack_.pop_back();
    return value();
  }
  // "in nodes[5].translation[1]: " for the element being read (the first levels only when deep).
  std::string where() const {
    std::string path;
    for (size_t i = 0; i < stack_.size(); ++i) {
      const Level& l = stack_[i];
      if (i == 8 && stack_.size() > 12) {
        path += "... (" + str(stack_.size()) + " levels)";
        break;
      }
      if (l.array) path += "[" + str(l.index) + "]";
      else if (!l.key.empty()) path += (path.empty() ? "" : ".") + l.key;
    }
    return path.empty() ? std::string() : "in " + path + ": ";
  }
};

// An external buffer or image URI: data: URIs within the size limit; otherwise no scheme, and (unless
// allowed) a relative path that, percent-decoded, with `..` and symlinks resolved, names a file
// inside the model's folder.
void check_uri_confined(const std::string& file, const std::string& where, const std::string& uri, const LoadOptions& options,
                        const std::filesystem::path& folder, const UriResolver* memory_resolver) {
  if (uri.empty()) return;
  const std::string shown = "uri '" + (uri.size() > 200 ? uri.substr(0, 200) + "..." : uri) + "'";
  if (uri.rfind("data:", 0) == 0) {
    if (uri.size() > options.limits.max_data_uri_bytes)
      fail_limit(file, where + ": the data URI's length in bytes", uri.size(), options.limits.max_data_uri_bytes, "max_data_uri_bytes");
    return;
  }
  if (has_uri_scheme(uri)) fail(file, where + ": " + shown + " has a scheme other than data: (only files in the model's folder are read)");
  const std::string decoded = percent_decode(uri);
  if (decoded.find('\0') != std::string::npos) fail(file, where + ": " + shown + " holds a NUL byte");
  // tinygltf joins every URI to the folder, so an absolute path is an error even when outside
  // files are allowed (it would name a file in the folder, not the one it says).
  if (std::filesystem::path(decoded).is_absolute() || decoded[0] == '\\')
    fail(file, where + ": " + shown + " is an absolute path, outside the model's folder (URIs are relative to it)");
  if (memory_resolver) {
    if (!*memory_resolver)
      fail(file, where + ": " + shown + " names an external file, and a document read from memory has no folder (pass a UriResolver)");
    return;  // the resolver decides what the URI names
  }
  if (options.allow_outside_uris) return;
  const std::string allow = " (LoadOptions::allow_outside_uris, --allow-outside-uris, allows it)";
  if (!resolves_inside(folder, folder / decoded))
    fail(file, where + ": " + shown + " resolves outside the model's folder '" + folder.string() + "'" + allow);
}

// What tinygltf would choke on before our own checks run (see JsonChecker), and images whose
// bufferView bytes lie outside their buffer (tinygltf hands that range to the image callback
// unchecked).
void check_json(const std::string& file, const char* text, size_t size, const LoadOptions& options,
                const std::filesystem::path& folder, const UriResolver* memory_resolver) {
  if (size == 0) fail(file, "JSON: the document is empty");
  const LoadLimits& limits = options.limits;
  JsonChecker checker;
  if (!nlohmann::json::sax_parse(text, text + size, &checker)) fail(file, "JSON: " + checker.problem);
  const nlohmann::json doc = nlohmann::json::parse(text, text + size);
  if (!doc.is_object()) fail(file, "JSON: the top level is not an object");
  const auto array = [&](const char* key) -> const nlohmann::json& {
    static const nlohmann::json empty = nlohmann::json::array();
    const auto it = doc.find(key);
    return it != doc.end() && it->is_array() ? *it : empty;
  };
  const auto unsigned_at = [](const nlohmann::json& o, const char* key, uint64_t fallback) {
    const auto it = o.find(key);
    return it != o.end() && it->is_number_unsigned() ? it->get<uint64_t>() : fallback;
  };
  const auto& images = array("images");
  const auto& views = array("bufferViews");
  const auto& buffers = array("buffers");
  if (array("nodes").size() > limits.max_joints) fail_limit(file, "the node count", array("nodes").size(), limits.max_joints, "max_joints");
  for (size_t i = 0; i < buffers.size(); ++i) {
    if (!buffers[i].is_object()) continue;
    const uint64_t length = unsigned_at(buffers[i], "byteLength", 0);
    if (length > limits.max_buffer_bytes)
      fail_limit(file, "buffer " + str(i) + ": byteLength", length, limits.max_buffer_bytes, "max_buffer_bytes");
  }
  const auto check_uri = [&](const nlohmann::json& element, const std::string& where) {
    const auto it = element.find("uri");
    if (it == element.end() || !it->is_string()) return;
    check_uri_confined(file, where, it->get<std::string>(), options, folder, memory_resolver);
  };
  for (size_t i = 0; i < buffers.size(); ++i)
    if (buffers[i].is_object()) check_uri(buffers[i], "buffer " + str(i));
  for (size_t i = 0; i < images.size(); ++i)
    if (images[i].is_object()) check_uri(images[i], "image " + str(i));
  const auto& animations = array("animations");
  for (size_t i = 0; i < animations.size(); ++i) {
    if (!animations[i].is_object()) continue;
    const auto it = animations[i].find("channels");
    if (it != animations[i].end() && it->is_array() && it->size() > limits.max_channels)
      fail_limit(file, "animation " + str(i) + ": the channel count", it->size(), limits.max_channels, "max_channels");
  }
  for (size_t i = 0; i < images.size(); ++i) {
    if (!images[i].is_object()) continue;
    const uint64_t v = unsigned_at(images[i], "bufferView", UINT64_MAX);
    if (v == UINT64_MAX) continue;
    const std::string where = "image " + str(i) + ": bufferView " + str(v);
    if (v >= views.size() || !views[v].is_object()) fail(file, where + " out of range (" + str(views.size()) + " bufferViews)");
    const uint64_t buffer = unsigned_at(views[v], "buffer", UINT64_MAX);
    if (buffer >= buffers.size() || !buffers[buffer].is_object()) fail(file, where + ": names missing buffer " + str(buffer));
    const uint64_t offset = unsigned_at(views[v], "byteOffset", 0), length = unsigned_at(views[v], "byteLength", 0);
    const uint64_t available = unsigned_at(buffers[buffer], "byteLength", 0);
    if (offset > available || length > available - offset)
      fail(file, where + ": bytes " + str(offset) + " + " + str(length) + " run past the end of buffer " + str(buffer) +
                     " (" + str(available) + " bytes)");
  }
}

// External buffers and images are looked up in the document's folder only (tinygltf also tries the
// process's working folder, which would pick up an unrelated file of the same name), and, unless
// allowed, must resolve inside it (check_uri_confined checked the URIs; this is the second line,
// on the paths tinygltf actually opens). Each file's size is checked before it is read.
struct BesideDocument {
  std::string folder;             // absolute, with a trailing '/', as tinygltf joins it
  std::filesystem::path canonical;  // the folder's canonical path
  const LoadOptions* options;
  // A document read from memory: the URIs go to the resolver (folder is empty), each once.
  const UriResolver* resolver = nullptr;
  std::map<std::string, Result<std::string>> resolved;
};

const Result<std::string>& resolve(BesideDocument& beside, const std::string& uri) {
  auto it = beside.resolved.find(uri);
  if (it == beside.resolved.end()) {
    Result<std::string> r = Error("no resolver");
    try {
      r = (*beside.resolver)(percent_decode(uri));
    } catch (const std::exception& e) {
      r = Error(e.what());
    }
    it = beside.resolved.emplace(uri, std::move(r)).first;
  }
  return it->second;
}

bool confined(const std::string& path, const BesideDocument& beside) {
  return path.rfind(beside.folder, 0) == 0 && (beside.options->allow_outside_uris || resolves_inside(beside.canonical, path));
}

bool exists_beside_document(const std::string& path, void* user) {
  if (static_cast<const BesideDocument*>(user)->resolver) return true;  // read_beside_document reports what fails
  return confined(path, *static_cast<const BesideDocument*>(user)) && tinygltf::FileExists(path, nullptr);
}

std::string expand_nothing(const std::string& path, void*) { return path; }

bool read_beside_document(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  auto& beside = *static_cast<BesideDocument*>(user);
  if (beside.resolver) {
    const Result<std::string>& r = resolve(beside, path);
    if (!r.ok()) {
      if (err) *err += "'" + path + "' cannot be resolved: " + r.error().what() + "\n";
      return false;
    }
    if (r.value().size() > beside.options->limits.max_buffer_bytes) {
      if (err)
        *err += "'" + path + "' has " + std::to_string(r.value().size()) + " bytes, over the limit of " +
                std::to_string(beside.options->limits.max_buffer_bytes) + " (LoadLimits::max_buffer_bytes)\n";
      return false;
    }
    out->assign(r.value().begin(), r.value().end());
    return true;
  }
  if (!confined(path, beside)) {
    if (err) *err += "'" + path + "' lies outside the model's folder\n";
    return false;
  }
  std::error_code ec;
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (!ec && size > beside.options->limits.max_buffer_bytes) {
    if (err)
      *err += "'" + path + "' has " + std::to_string(size) + " bytes, over the limit of " +
              std::to_string(beside.options->limits.max_buffer_bytes) + " (LoadLimits::max_buffer_bytes)\n";
    return false;
  }
  return tinygltf::ReadWholeFile(out, err, path, nullptr);
}

bool write_nothing(std::string* err, const std::string& path, const std::vector<unsigned char>&, void*) {
  if (err) *err += "the reader does not write files (" + path + ")\n";
  return false;
}

// Index references and byte ranges of the whole document, so nothing below (and no writer that puts
// the document back) meets an index or a byte range that is not there.
void check_document(const std::string& file, const tinygltf::Model& m, const LoadLimits& limits) {
  const auto ref = [&](const std::string& where, const char* kind, int index, size_t count, bool optional) {
    if (optional && index == -1) return;
    if (index < 0 || static_cast<size_t>(index) >= count)
      fail(file, where + ": " + kind + " " + std::to_string(index) + " out of range (the file has " + str(count) + ")");
  };
  for (size_t i = 0; i < m.bufferViews.size(); ++i) {
    const tinygltf::BufferView& v = m.bufferViews[i];
    const std::string where = "bufferView " + str(i);
    ref(where, "buffer", v.buffer, m.buffers.size(), false);
    const size_t available = m.buffers[v.buffer].data.size();
    if (v.byteOffset > available || v.byteLength > available - v.byteOffset)
      fail(file, where + ": bytes " + str(v.byteOffset) + " + " + str(v.byteLength) + " run past the end of buffer " +
                     std::to_string(v.buffer) + " (" + str(available) + " bytes)");
  }
  const auto fits = [](size_t offset, size_t count, size_t stride, size_t element, size_t length) {
    return offset <= length && element <= length - offset && (count <= 1 || (count - 1) <= (length - offset - element) / stride);
  };
  for (size_t i = 0; i < m.accessors.size(); ++i) {
    const tinygltf::Accessor& a = m.accessors[i];
    const std::string where = "accessor " + str(i);
    ref(where, "bufferView", a.bufferView, m.bufferViews.size(), true);
    const int csize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
    const int components = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
    if (csize <= 0) fail(file, where + ": unknown componentType " + std::to_string(a.componentType));
    if (components <= 0) fail(file, where + ": unknown type " + std::to_string(a.type));
    if (a.count == 0) fail(file, where + ": count is 0 (an accessor holds at least one element)");
    if (a.count > (size_t{1} << 28)) fail(file, where + ": count " + str(a.count) + " is implausibly large");
    const size_t element = static_cast<size_t>(csize) * components;
    if (a.bufferView < 0 && a.count * element > limits.max_buffer_bytes)  // all zeros, but read as floats all the same
      fail_limit(file, where + ": without a bufferView, its size in bytes", a.count * element, limits.max_buffer_bytes,
                 "max_buffer_bytes");
    if (a.bufferView >= 0) {
      const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
      const size_t stride = v.byteStride ? v.byteStride : element;
      if (!fits(a.byteOffset, a.count, stride, element, v.byteLength))
        fail(file, where + ": count " + str(a.count) + " (" + str(element) + "-byte elements, stride " + str(stride) +
                       ", from byte " + str(a.byteOffset) + ") runs past the end of bufferView " + std::to_string(a.bufferView) +
                       " (" + str(v.byteLength) + " bytes)");
    }
    if (a.sparse.isSparse) {
      const auto& sp = a.sparse;
      if (sp.count <= 0 || static_cast<size_t>(sp.count) > a.count)
        fail(file, where + ": sparse count " + std::to_string(sp.count) + " is not in 1.." + str(a.count));
      ref(where + " sparse indices", "bufferView", sp.indices.bufferView, m.bufferViews.size(), false);
      ref(where + " sparse values", "bufferView", sp.values.bufferView, m.bufferViews.size(), false);
      const int isize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(sp.indices.componentType));
      if (isize <= 0 || sp.indices.componentType == TINYGLTF_COMPONENT_TYPE_FLOAT)
        fail(file, where + ": sparse indices have componentType " + std::to_string(sp.indices.componentType));
      if (sp.indices.byteOffset < 0 || sp.values.byteOffset < 0) fail(file, where + ": negative sparse byteOffset");
      const size_t n = static_cast<size_t>(sp.count);
      if (!fits(sp.indices.byteOffset, n, isize, isize, m.bufferViews[sp.indices.bufferView].byteLength))
        fail(file, where + ": sparse indices run past the end of bufferView " + std::to_string(sp.indices.bufferView));
      if (!fits(sp.values.byteOffset, n, element, element, m.bufferViews[sp.values.bufferView].byteLength))
        fail(file, where + ": sparse values run past the end of bufferView " + std::to_string(sp.values.bufferView));
    }
  }
  for (size_t i = 0; i < m.images.size(); ++i) ref("image " + str(i), "bufferView", m.images[i].bufferView, m.bufferViews.size(), true);
  for (size_t i = 0; i < m.textures.size(); ++i) {
    ref("texture " + str(i), "sampler", m.textures[i].sampler, m.samplers.size(), true);
    ref("texture " + str(i), "image", m.textures[i].source, m.images.size(), true);
  }
  for (size_t i = 0; i < m.materials.size(); ++i) {
    const tinygltf::Material& mat = m.materials[i];
    const std::string where = "material " + str(i);
    ref(where + " baseColorTexture", "texture", mat.pbrMetallicRoughness.baseColorTexture.index, m.textures.size(), true);
    ref(where + " metallicRoughnessTexture", "texture", mat.pbrMetallicRoughness.metallicRoughnessTexture.index,
        m.textures.size(), true);
    ref(where + " normalTexture", "texture", mat.normalTexture.index, m.textures.size(), true);
    ref(where + " occlusionTexture", "texture", mat.occlusionTexture.index, m.textures.size(), true);
    ref(where + " emissiveTexture", "texture", mat.emissiveTexture.index, m.textures.size(), true);
  }
  for (size_t i = 0; i < m.meshes.size(); ++i)
    for (size_t p = 0; p < m.meshes[i].primitives.size(); ++p) {
      const tinygltf::Primitive& prim = m.meshes[i].primitives[p];
      const std::string where = "mesh " + str(i) + " primitive " + str(p);
      for (const auto& [name, accessor] : prim.attributes) ref(where + " attribute " + name, "accessor", accessor, m.accessors.size(), false);
      ref(where + " indices", "accessor", prim.indices, m.accessors.size(), true);
      ref(where, "material", prim.material, m.materials.size(), true);
      for (size_t t = 0; t < prim.targets.size(); ++t)
        for (const auto& [name, accessor] : prim.targets[t])
          ref(where + " morph target " + str(t) + " " + name, "accessor", accessor, m.accessors.size(), false);
    }
  for (size_t i = 0; i < m.nodes.size(); ++i) {
    const tinygltf::Node& n = m.nodes[i];
    const std::string where = "node " + str(i);
    ref(where, "mesh", n.mesh, m.meshes.size(), true);
    ref(where, "skin", n.skin, m.skins.size(), true);
    ref(where, "camera", n.camera, m.cameras.size(), true);
  }
  for (size_t i = 0; i < m.skins.size(); ++i) {
    ref("skin " + str(i) + " inverseBindMatrices", "accessor", m.skins[i].inverseBindMatrices, m.accessors.size(), true);
    ref("skin " + str(i) + " skeleton", "node", m.skins[i].skeleton, m.nodes.size(), true);
  }
  size_t keys = 0;  // over every sampler of every animation: accessors may share bytes, the keys read add up
  for (size_t i = 0; i < m.animations.size(); ++i) {
    const tinygltf::Animation& anim = m.animations[i];
    if (anim.channels.size() > limits.max_channels)
      fail_limit(file, "animation " + str(i) + ": the channel count", anim.channels.size(), limits.max_channels, "max_channels");
    for (size_t s = 0; s < anim.samplers.size(); ++s) {
      const std::string where = "animation " + str(i) + " sampler " + str(s);
      ref(where + " input", "accessor", anim.samplers[s].input, m.accessors.size(), false);
      ref(where + " output", "accessor", anim.samplers[s].output, m.accessors.size(), false);
      const size_t count = m.accessors[anim.samplers[s].input].count;
      if (count > limits.max_frames) fail_limit(file, where + " input: the key count", count, limits.max_frames, "max_frames");
    }
    for (const auto& c : anim.channels)
      if (c.sampler >= 0 && static_cast<size_t>(c.sampler) < anim.samplers.size()) keys += m.accessors[anim.samplers[c.sampler].input].count;
  }
  if (keys > limits.max_total_keys)
    fail_limit(file, "the key count over all animation channels", keys, limits.max_total_keys, "max_total_keys");
  for (size_t i = 0; i < m.scenes.size(); ++i)
    for (int node : m.scenes[i].nodes) ref("scene " + str(i), "node", node, m.nodes.size(), false);
  ref("the document's default scene", "scene", m.defaultScene, m.scenes.size(), true);
}

// Reads accessor elements as floats (normalised integers converted per the glTF spec). The byte
// range was checked by check_document; `components` is the expected component count per element.
std::vector<float> read_floats(const std::string& file, const tinygltf::Model& m, int index, int components,
                               const std::string& element) {
  if (index < 0 || index >= static_cast<int>(m.accessors.size()))
    fail(file, element + ": accessor " + std::to_string(index) + " out of range (" + str(m.accessors.size()) + " accessors)");
  const tinygltf::Accessor& a = m.accessors[index];
  const std::string where = element + ": accessor " + std::to_string(index);
  const int have = tinygltf::GetNumComponentsInType(static_cast<uint32_t>(a.type));
  if (have != components)
    fail(file, where + ": has " + std::to_string(have) + " components per element, expected " + std::to_string(components));
  if (a.sparse.isSparse) fail(file, where + ": sparse accessors are not supported here");
  const int csize = tinygltf::GetComponentSizeInBytes(static_cast<uint32_t>(a.componentType));
  if (csize <= 0) fail(file, where + ": unknown component type " + std::to_string(a.componentType));
  std::vector<float> out(a.count * components, 0.0f);
  if (a.bufferView < 0) return out;  // all zeros, as the spec says
  const tinygltf::BufferView& v = m.bufferViews[a.bufferView];
  const std::vector<unsigned char>& data = m.buffers[v.buffer].data;
  const size_t elem = static_cast<size_t>(csize) * components;
  const size_t stride = v.byteStride ? v.byteStride : elem;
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
      if (!std::isfinite(x)) fail(file, where + ": element " + str(i) + " is not a finite number");
      out[i * components + c] = x;
    }
  }
  return out;
}

bool finite_all(const std::vector<double>& v) {
  return std::all_of(v.begin(), v.end(), [](double x) { return std::isfinite(x); });
}

Transform node_transform(const std::string& file, const tinygltf::Node& n, int index) {
  const std::string where = "node " + std::to_string(index) + " ('" + n.name + "')";
  const auto check = [&](const std::vector<double>& v, size_t size, const char* property) {
    if (!v.empty() && v.size() != size)
      fail(file, where + ": " + property + " has " + str(v.size()) + " numbers, expected " + str(size));
    if (!finite_all(v)) fail(file, where + ": " + property + " is not finite");
  };
  check(n.matrix, 16, "matrix");
  check(n.translation, 3, "translation");
  check(n.rotation, 4, "rotation");
  check(n.scale, 3, "scale");
  Transform t;
  if (n.matrix.size() == 16) {
    glm::mat4 m;
    for (int i = 0; i < 16; ++i) glm::value_ptr(m)[i] = static_cast<float>(n.matrix[i]);
    if (std::abs(m[0][3]) + std::abs(m[1][3]) + std::abs(m[2][3]) + std::abs(m[3][3] - 1.0f) > 1e-5f)
      fail(file, where + ": matrix is not affine (its last row is not 0, 0, 0, 1)");
    t = Transform::from_matrix(m);
  } else {
    if (n.translation.size() == 3) t.translation = {n.translation[0], n.translation[1], n.translation[2]};
    if (n.rotation.size() == 4) t.rotation = glm::quat(float(n.rotation[3]), float(n.rotation[0]), float(n.rotation[1]), float(n.rotation[2]));
    if (n.scale.size() == 3) t.scale = {n.scale[0], n.scale[1], n.scale[2]};
  }
  const float q = glm::length(t.rotation);
  if (!std::isfinite(q) || !std::isfinite(t.translation.x + t.translation.y + t.translation.z + t.scale.x + t.scale.y + t.scale.z))
    fail(file, where + ": transform out of float range");
  if (q < 1e-6f) fail(file, where + ": zero rotation quaternion");
  t.rotation = t.rotation / q;
  return t;
}

struct NodeGraph {
  std::vector<int> parent;            // -1 for roots
  std::vector<Transform> local;       // default node transforms
  std::vector<glm::mat4> world;       // default world transforms
};

NodeGraph build_graph(const std::string& file, const tinygltf::Model& m, const LoadLimits& limits) {
  const int n = static_cast<int>(m.nodes.size());
  NodeGraph g;
  g.parent.assign(n, -1);
  g.local.resize(n);
  for (int i = 0; i < n; ++i) {
    g.local[i] = node_transform(file, m.nodes[i], i);
    for (int c : m.nodes[i].children) {
      if (c < 0 || c >= n)
        fail(file, "node " + std::to_string(i) + ": child node " + std::to_string(c) + " out of range (" + str(m.nodes.size()) + " nodes)");
      if (c == i) fail(file, "node " + std::to_string(i) + ": is its own child (a cycle)");
      if (g.parent[c] != -1)
        fail(file, "node " + std::to_string(c) + ": has two parents (nodes " + std::to_string(g.parent[c]) + " and " + std::to_string(i) + ")");
      g.parent[c] = i;
    }
  }
  // Top-down from the parentless nodes; with one parent per node, whatever is not reached lies on a cycle.
  g.world.assign(n, glm::mat4(1.0f));
  std::vector<char> reached(n, 0);
  std::vector<int> queue;
  for (int i = 0; i < n; ++i)
    if (g.parent[i] == -1) queue.push_back(i), reached[i] = 1, g.world[i] = g.local[i].matrix();
  std::vector<size_t> depth(n, 0);
  for (size_t q = 0; q < queue.size(); ++q)
    for (int c : m.nodes[queue[q]].children) {
      g.world[c] = g.world[queue[q]] * g.local[c].matrix();
      reached[c] = 1;
      depth[c] = depth[queue[q]] + 1;
      if (depth[c] > limits.max_depth)
        fail_limit(file, "node " + std::to_string(c) + ": the hierarchy depth", depth[c], limits.max_depth, "max_depth");
      queue.push_back(c);
    }
  for (int i = 0; i < n; ++i)
    if (!reached[i]) fail(file, "node " + std::to_string(i) + " ('" + m.nodes[i].name + "'): the node hierarchy has a cycle through it");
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

bool keep_image_bytes(tinygltf::Image* image, int index, std::string* err, std::string*, int, int,
                      const unsigned char* bytes, int size, void* user) {
  // The reader passes its model: tinygltf does not check that an image's bufferView lies inside its
  // buffer (read_gltf's JSON check does, this is the second line).
  if (const auto* m = static_cast<const tinygltf::Model*>(user); m && image->bufferView >= 0) {
    const size_t v = static_cast<size_t>(image->bufferView);
    const bool inside = v < m->bufferViews.size() && static_cast<size_t>(m->bufferViews[v].buffer) < m->buffers.size() &&
                        m->bufferViews[v].byteOffset + static_cast<size_t>(std::max(size, 0)) <=
                            m->buffers[m->bufferViews[v].buffer].data.size();
    if (!inside) {
      if (err) *err += "image " + std::to_string(index) + ": bufferView " + std::to_string(v) + " runs past the end of its buffer\n";
      return false;
    }
  }
  image->image.assign(bytes, bytes + std::max(size, 0));
  image->as_is = true;
  return true;
}

namespace {

// The document once its bytes are checked: tinygltf, then the skeleton, bind pose and clips.
Result<Character> read_document(const std::string& path, std::string_view bytes, bool binary, BesideDocument& beside,
                                const LoadOptions& options) {
  try {
    const LoadLimits& limits = options.limits;
    auto asset = std::make_shared<GltfAsset>();
    tinygltf::Model& m = asset->model;
    tinygltf::TinyGLTF loader;
    loader.SetImageLoader(keep_image_bytes, &m);
    loader.SetStoreOriginalJSONForExtrasAndExtensions(false);
    loader.SetFsCallbacks({exists_beside_document, expand_nothing, read_beside_document, write_nothing, &beside});
    std::string err, warn;
    bool ok = false;
    try {
      const auto* data = reinterpret_cast<const unsigned char*>(bytes.data());
      ok = binary ? loader.LoadBinaryFromMemory(&m, &err, &warn, data, static_cast<unsigned int>(bytes.size()), beside.folder)
                  : loader.LoadASCIIFromString(&m, &err, &warn, bytes.data(), static_cast<unsigned int>(bytes.size()),
                                               beside.folder);
    } catch (const std::exception& e) {
      return Error(path + ": not a valid glTF document: " + e.what());
    }
    if (!ok) {
      while (!err.empty() && (err.back() == '\n' || err.back() == ' ')) err.pop_back();
      for (size_t at; (at = err.find('\n')) != std::string::npos;) err.replace(at, 1, "; ");
      return Error(path + ": cannot load the glTF document: " + (err.empty() ? "unknown error" : err));
    }
    check_document(path, m, limits);

    Character ch;
    ch.path = path;
    ch.format = FileFormat::kGltf;
    for (size_t i = 0; i < m.images.size(); ++i)
      if (m.images[i].image.empty() && !m.images[i].uri.empty() && m.images[i].uri.rfind("data:", 0) != 0)
        ch.notes.push_back("image " + str(i) + " ('" + m.images[i].uri + "') cannot be read; a writer keeps the reference as it is");
    const NodeGraph g = build_graph(path, m, limits);
    const int skin_index = pick_skin(path, m, ch.notes);
    if (skin_index < 0) return Error(path + ": has no skin, so no skeleton to retarget (a skinned glTF is required)");
    asset->skin = skin_index;
    const tinygltf::Skin& skin = m.skins[skin_index];

    // The skeleton is the skin's joints plus every node on the paths from them up to their lowest
    // common ancestor, so several root joints or a non-joint node between joints still form one tree.
    std::vector<std::vector<int>> paths;
    for (int j : skin.joints) paths.push_back(path_to_root(g, j));
    const int lca = lowest_common_ancestor(paths);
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
        if (std::abs(om[0][3]) + std::abs(om[1][3]) + std::abs(om[2][3]) + std::abs(om[3][3] - 1.0f) > 1e-5f)
          return Error(path + ": skin " + std::to_string(skin_index) + ": inverse bind matrix of joint '" +
                       m.nodes[skin.joints[k]].name + "' is not affine (its last row is not 0, 0, 0, 1)");
        // Singular relative to its scale (a joint scaled by 1e4, a Z-up cm armature under a x100 node,
        // has a determinant of 1e-12 and is fine).
        const float axes = glm::length(glm::vec3(om[0])) * glm::length(glm::vec3(om[1])) * glm::length(glm::vec3(om[2]));
        if (!(axes > 0.0f) || !(std::abs(glm::determinant(glm::mat3(om))) >= 1e-6f * axes))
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
              if (!(jv[v] >= 0.0f && jv[v] < static_cast<float>(sj.size())))
                return Error(path + ": " + elem + ": vertex " + str(v / 4) + " names joint " + std::to_string(jv[v]) +
                             ", out of range for skin " + std::to_string(node.skin) + " (" + str(sj.size()) + " joints)");
              const size_t k = static_cast<size_t>(jv[v]);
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
        const std::string elem = "animation " + std::to_string(ai) + (anim.name.empty() ? "" : " ('" + anim.name + "')") +
                                 " channel " + std::to_string(ci);
        if (c.sampler < 0 || c.sampler >= static_cast<int>(anim.samplers.size()))
          return Error(path + ": " + elem + ": sampler " + std::to_string(c.sampler) + " out of range (" +
                       str(anim.samplers.size()) + " samplers)");
        if (c.target_node < 0 || c.target_node >= static_cast<int>(m.nodes.size()))
          return Error(path + ": " + elem + ": target node " + std::to_string(c.target_node) + " out of range (" +
                       str(m.nodes.size()) + " nodes)");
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
            return Error(path + ": " + elem + ": key times are not strictly increasing at key " + std::to_string(k) + " (" +
                         std::to_string(out.times[k - 1]) + " s, then " + std::to_string(out.times[k]) + " s)");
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
        if (out.path == ChannelPath::kRotation)
          for (size_t k = 0; k < out.times.size(); ++k) {
            const float* q = out.values.data() + k * per_key + (per_key == 12 ? 4 : 0);  // cubic: the value, not a tangent
            if (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3] < 1e-12f)
              return Error(path + ": " + elem + ": rotation key " + str(k) + " is a zero quaternion");
          }
        clip.channels.push_back(std::move(out));
      }
      std::sort(all_times.begin(), all_times.end());
      for (float t : all_times)
        if (clip.frame_times.empty() || t - clip.frame_times.back() > 1e-6f) clip.frame_times.push_back(t);
      clip.duration = clip.frame_times.empty() ? 0.0f : clip.frame_times.back();
      const std::string where = "animation " + std::to_string(ai) + " ('" + clip.name + "')";
      if (clip.frame_times.size() > limits.max_frames)
        fail_limit(path, where + ": the frame count", clip.frame_times.size(), limits.max_frames, "max_frames");
      if (clip.duration > limits.max_duration_s)
        return Error(path + ": " + where + ": the duration is " + std::to_string(clip.duration) + " s, over the limit of " +
                     std::to_string(limits.max_duration_s) + " s (LoadLimits::max_duration_s)");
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

}  // namespace

Result<Character> read_gltf(const std::string& path, const LoadOptions& options) {
  try {
    const LoadLimits& limits = options.limits;
    std::error_code ec;
    if (!std::filesystem::exists(path, ec)) return Error(path + ": no such file", ErrorCode::kIo);
    if (!std::filesystem::is_regular_file(path, ec)) return Error(path + ": not a regular file");
    const uint64_t size = std::filesystem::file_size(path, ec);
    if (ec) return Error(path + ": cannot read the file size: " + ec.message());
    std::string ext = std::filesystem::path(path).extension().string();
    std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
    // A GLB is recognised by its magic too, whatever the file is called. Its header and chunk
    // headers are checked against the file's size before the body is read.
    const bool binary = ext == ".glb" || read_file_range(path, 0, 4) == "glTF";
    if (binary) check_glb(path, size, limits, [&](uint64_t at, size_t n) { return read_file_range(path, at, n); });
    if (size > std::numeric_limits<uint32_t>::max()) return Error(path + ": larger than 4 GiB, which glTF does not allow");
    StringLengthScan scan(path, limits.max_data_uri_bytes);
    // A .gltf is scanned before it is read (block by block, nothing kept); a .glb's JSON chunk once read.
    if (!binary) read_file_blocks(path, limits.max_file_bytes, [&](const char* p, size_t n) { scan.feed(p, n); });
    const FileBuffer file(path, limits.max_file_bytes);
    const std::string_view bytes = file.bytes();
    std::pair<size_t, size_t> json{0, bytes.size()};
    if (binary) {
      json = check_glb(path, bytes.size(), limits, [&](uint64_t at, size_t n) { return std::string(bytes.substr(at, n)); });
      scan.feed(bytes.data() + json.first, json.second);
    }
    BesideDocument beside{std::filesystem::absolute(path).parent_path().string(), {}, &options, nullptr, {}};
    beside.canonical = canonical_folder(beside.folder);
    if (beside.folder.empty() || beside.folder.back() != '/') beside.folder += '/';
    check_json(path, bytes.data() + json.first, json.second, options, beside.canonical, nullptr);
    return read_document(path, bytes, binary, beside, options);

  } catch (const Error& e) {
    return e;
  } catch (const std::exception& e) {
    return Error(path + ": " + e.what());
  }
}

Result<Character> read_gltf_bytes(std::string_view bytes_in, bool binary, const std::string& name, const LoadOptions& options,
                                  const UriResolver& resolver) {
  try {
    const LoadLimits& limits = options.limits;
    if (bytes_in.size() > limits.max_file_bytes)
      fail_limit(name, "the file size in bytes", bytes_in.size(), limits.max_file_bytes, "max_file_bytes");
    if (bytes_in.size() > std::numeric_limits<uint32_t>::max()) return Error(name + ": larger than 4 GiB, which glTF does not allow");
    const std::string_view bytes = bytes_in;  // parsed where the caller keeps them
    std::pair<size_t, size_t> json{0, bytes.size()};
    if (binary) json = check_glb(name, bytes.size(), limits, [&](uint64_t at, size_t n) { return std::string(bytes.substr(at, n)); });
    StringLengthScan scan(name, limits.max_data_uri_bytes);
    scan.feed(bytes.data() + json.first, json.second);
    BesideDocument beside{"", {}, &options, nullptr, {}};
    beside.resolver = &resolver;
    check_json(name, bytes.data() + json.first, json.second, options, beside.canonical, &resolver);
    return read_document(name, bytes, binary, beside, options);
  } catch (const Error& e) {
    return e;
  } catch (const std::exception& e) {
    return Error(name + ": " + e.what());
  }
}

Result<CharacterMeshes> read_meshes(const Character& character) {
  CharacterMeshes out;
  if (character.format == FileFormat::kFbx && character.asset) return static_cast<const FbxAsset*>(character.asset.get())->meshes;
  if (character.format != FileFormat::kGltf || !character.asset) return out;
  const std::string& file = character.path;
  try {
    const auto& asset = *static_cast<const GltfAsset*>(character.asset.get());
    const tinygltf::Model& m = asset.model;
    const Skeleton& s = character.skeleton;
    const NodeGraph g = build_graph(file, m, default_load_options().limits);
    std::map<int, int> joint_of_node;
    for (size_t j = 0; j < asset.joint_nodes.size(); ++j) joint_of_node[asset.joint_nodes[j]] = static_cast<int>(j);
    for (const tinygltf::Image& image : m.images) out.images.push_back({image.mimeType, image.image});

    for (size_t ni = 0; ni < m.nodes.size(); ++ni) {
      const tinygltf::Node& node = m.nodes[ni];
      if (node.mesh < 0 || node.mesh >= static_cast<int>(m.meshes.size())) continue;
      // Where the vertices go in the bind pose (M) and which skeleton joint each skin slot is.
      glm::mat4 to_bind(1.0f);
      std::vector<int> slot_joint;  // skin joint slot -> skeleton joint (-1: not in the skeleton)
      int rigid_joint = -1;
      if (node.skin >= 0 && node.skin < static_cast<int>(m.skins.size())) {
        const tinygltf::Skin& skin = m.skins[node.skin];
        std::vector<float> ibm;
        if (skin.inverseBindMatrices >= 0)
          ibm = read_floats(file, m, skin.inverseBindMatrices, 16, "skin " + str(node.skin) + " inverseBindMatrices");
        bool found = false;
        for (size_t k = 0; k < skin.joints.size(); ++k) {
          const auto it = joint_of_node.find(skin.joints[k]);
          slot_joint.push_back(it == joint_of_node.end() ? -1 : it->second);
          if (found || it == joint_of_node.end()) continue;
          const glm::mat4 inverse_bind = ibm.size() >= 16 * (k + 1) ? glm::make_mat4(ibm.data() + 16 * k) : glm::mat4(1.0f);
          to_bind = s.bind_world[it->second] * inverse_bind;
          found = true;
        }
        if (!found) continue;  // a skin that shares no joint with the skeleton
      } else {
        for (int p = static_cast<int>(ni); p != -1 && rigid_joint < 0; p = g.parent[p]) {
          const auto it = joint_of_node.find(p);
          if (it != joint_of_node.end()) {
            rigid_joint = it->second;
            to_bind = s.bind_world[rigid_joint] * glm::inverse(g.world[p]) * g.world[ni];
          }
        }
        if (rigid_joint < 0) continue;  // not attached to the skeleton
      }
      const glm::mat3 normal_to_bind = glm::transpose(glm::inverse(glm::mat3(to_bind)));
      const tinygltf::Mesh& mesh = m.meshes[node.mesh];
      for (size_t pi = 0; pi < mesh.primitives.size(); ++pi) {
        const tinygltf::Primitive& prim = mesh.primitives[pi];
        const int mode = prim.mode < 0 ? TINYGLTF_MODE_TRIANGLES : prim.mode;
        if (mode != TINYGLTF_MODE_TRIANGLES && mode != TINYGLTF_MODE_TRIANGLE_STRIP && mode != TINYGLTF_MODE_TRIANGLE_FAN) continue;
        const auto position = prim.attributes.find("POSITION");
        if (position == prim.attributes.end()) continue;
        MeshPrimitive out_prim;
        out_prim.name = (mesh.name.empty() ? "mesh " + str(node.mesh) : mesh.name) + "/" + str(pi);
        const std::string where = "mesh " + str(node.mesh) + " primitive " + str(pi);
        const std::vector<float> pos = read_floats(file, m, position->second, 3, where + " POSITION");
        const size_t n = pos.size() / 3;
        auto attribute = [&](const char* name, int components) {
          const auto it = prim.attributes.find(name);
          std::vector<float> v;
          if (it != prim.attributes.end()) v = read_floats(file, m, it->second, components, where + " " + name);
          if (!v.empty() && v.size() != n * components)
            fail(file, where + ": " + name + " has " + str(v.size() / components) + " elements for " + str(n) + " positions");
          return v;
        };
        const std::vector<float> normals = attribute("NORMAL", 3);
        const std::vector<float> uvs = attribute("TEXCOORD_0", 2);
        const std::vector<float> joints = slot_joint.empty() ? std::vector<float>{} : attribute("JOINTS_0", 4);
        const std::vector<float> weights = slot_joint.empty() ? std::vector<float>{} : attribute("WEIGHTS_0", 4);
        out_prim.positions.resize(n);
        out_prim.normals.assign(n, glm::vec3(0.0f));
        out_prim.joints.assign(n, glm::uvec4(rigid_joint < 0 ? 0 : rigid_joint, 0, 0, 0));
        out_prim.weights.assign(n, glm::vec4(1, 0, 0, 0));
        for (size_t v = 0; v < n; ++v) {
          out_prim.positions[v] = glm::vec3(to_bind * glm::vec4(pos[3 * v], pos[3 * v + 1], pos[3 * v + 2], 1.0f));
          if (!normals.empty())
            out_prim.normals[v] = glm::normalize(normal_to_bind * glm::vec3(normals[3 * v], normals[3 * v + 1], normals[3 * v + 2]));
          if (!uvs.empty()) out_prim.uvs.emplace_back(uvs[2 * v], uvs[2 * v + 1]);
          if (joints.empty() || weights.empty()) continue;
          glm::uvec4 jv(0);
          glm::vec4 wv(0.0f);
          for (int c = 0; c < 4; ++c) {
            const float slot = joints[4 * v + c];
            const float w = weights[4 * v + c];
            if (!(w > 0.0f) || !(slot >= 0.0f && slot < static_cast<float>(slot_joint.size()))) continue;
            const int j = slot_joint[static_cast<size_t>(slot)];
            if (j < 0) continue;
            jv[c] = static_cast<unsigned>(j);
            wv[c] = w;
          }
          const float sum = wv.x + wv.y + wv.z + wv.w;
          if (sum > 0.0f) out_prim.joints[v] = jv, out_prim.weights[v] = wv / sum;
        }
        // Triangles.
        std::vector<std::uint32_t> raw;
        if (prim.indices >= 0) {
          for (float i : read_floats(file, m, prim.indices, 1, where + " indices")) {
            if (!(i >= 0.0f && i < static_cast<float>(n))) fail(file, where + ": index " + std::to_string(i) + " out of range");
            raw.push_back(static_cast<std::uint32_t>(i));
          }
        } else {
          for (size_t v = 0; v < n; ++v) raw.push_back(static_cast<std::uint32_t>(v));
        }
        if (mode == TINYGLTF_MODE_TRIANGLES) {
          raw.resize(raw.size() / 3 * 3);
          out_prim.indices = std::move(raw);
        } else {
          for (size_t k = 2; k < raw.size(); ++k) {
            if (mode == TINYGLTF_MODE_TRIANGLE_FAN) out_prim.indices.insert(out_prim.indices.end(), {raw[0], raw[k - 1], raw[k]});
            else if (k % 2 == 0) out_prim.indices.insert(out_prim.indices.end(), {raw[k - 2], raw[k - 1], raw[k]});
            else out_prim.indices.insert(out_prim.indices.end(), {raw[k - 1], raw[k - 2], raw[k]});
          }
        }
        if (normals.empty()) {  // area-weighted face normals
          for (size_t t = 0; t + 2 < out_prim.indices.size(); t += 3) {
            const glm::vec3 a = out_prim.positions[out_prim.indices[t]], b = out_prim.positions[out_prim.indices[t + 1]],
                            c = out_prim.positions[out_prim.indices[t + 2]];
            const glm::vec3 face = glm::cross(b - a, c - a);
            for (int k = 0; k < 3; ++k) out_prim.normals[out_prim.indices[t + k]] += face;
          }
          for (glm::vec3& nv : out_prim.normals) nv = glm::length(nv) > 0.0f ? glm::normalize(nv) : glm::vec3(0, 1, 0);
        }
        if (prim.material >= 0 && prim.material < static_cast<int>(m.materials.size())) {
          const auto& pbr = m.materials[prim.material].pbrMetallicRoughness;
          if (pbr.baseColorFactor.size() == 4)
            out_prim.base_color = glm::vec4(pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2], pbr.baseColorFactor[3]);
          const int t = pbr.baseColorTexture.index;
          if (t >= 0 && t < static_cast<int>(m.textures.size())) {
            const int image = m.textures[t].source;
            if (image >= 0 && image < static_cast<int>(out.images.size()) && !out.images[image].bytes.empty()) out_prim.texture = image;
          }
        }
        if (!out_prim.indices.empty()) out.primitives.push_back(std::move(out_prim));
      }
    }
    return out;
  } catch (const Error& e) {
    return e;
  } catch (const std::exception& e) {
    return Error(file + ": " + e.what());
  }
}

}  // namespace chainshift::io
