// load_character: the reader a file name's extension or a FileKind stands for.
#include <algorithm>
#include <cctype>
#include <filesystem>

#include "chainshift/io.h"
#include "io_util.h"

namespace chainshift::io {

std::optional<FileKind> file_kind_from_name(const std::string& name) {
  std::string ext = std::filesystem::path(name).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (ext == ".gltf") return FileKind::kGltf;
  if (ext == ".glb") return FileKind::kGlb;
  if (ext == ".bvh") return FileKind::kBvh;
  if (ext == ".fbx") return FileKind::kFbx;
  return std::nullopt;
}

Result<Character> load_character(const std::string& path, const LoadOptions& options) {
  const std::optional<FileKind> kind = file_kind_from_name(path);
  if (!kind) {
    const std::string ext = std::filesystem::path(path).extension().string();
    return Error(path + ": unknown file type '" + ext + "' (expected .gltf, .glb, .bvh or .fbx)");
  }
  switch (*kind) {
    case FileKind::kGltf:
    case FileKind::kGlb: return read_gltf(path, options);
    case FileKind::kBvh: return read_bvh(path, options);
    case FileKind::kFbx: return read_fbx(path, options);
  }
  return Error(path + ": unknown file type");
}

Result<Character> load_character(std::string_view bytes, FileKind kind, const std::string& name, const LoadOptions& options,
                                 const UriResolver& resolver) {
  switch (kind) {
    case FileKind::kGltf: return read_gltf_bytes(bytes, false, name, options, resolver);
    case FileKind::kGlb: return read_gltf_bytes(bytes, true, name, options, resolver);
    case FileKind::kBvh: return read_bvh_bytes(bytes, name, options);
    case FileKind::kFbx: return read_fbx_bytes(bytes, name, options);
  }
  return Error(name + ": unknown FileKind " + std::to_string(static_cast<int>(kind)));
}

}  // namespace chainshift::io
