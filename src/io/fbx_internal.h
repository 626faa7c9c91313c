// Internals of the FBX reader: the asset it keeps (for src/io), and helpers exposed for the tests.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include <glm/glm.hpp>

#include "chainshift/io.h"

namespace chainshift::io {

// What the FBX reader keeps for the writer and the renderers (Character::asset of an FBX
// character): its meshes, in the bind pose's world space.
struct FbxAsset {
  CharacterMeshes meshes;
};

}  // namespace chainshift::io

namespace chainshift::io::fbx_detail {

struct Header {
  bool binary = false;
  int version = 0;  // 7400 for FBX 7.4; 0 when an ASCII file states none
};

// Binary ("Kaydara FBX Binary  \0" + version) or ASCII (a header block naming FBXHeaderExtension);
// FBX 7.x only. Throws Error naming `file` otherwise, before assimp sees the bytes.
Header check_header(const std::string& file, std::string_view bytes);

// The animation curves' key values (every KeyValueFloat array, binary or ASCII), read before assimp
// parses the file. assimp 5.2.5 splits a rotation curve's jump between two keys into keys at most
// 180 degrees apart (its issue 4395: a key of 8e17 degrees hangs it), so `keys` counts what it would
// make: each array's values plus the sum of its jumps over 180.
struct KeyScan {
  size_t arrays = 0, values = 0;
  double keys = 0.0;
};
// Throws Error naming `file` when a key value is not finite or `keys` would pass `max_keys`; a
// malformed file is left for assimp to refuse (the scan stops where the structure breaks).
KeyScan scan_key_values(const std::string& file, std::string_view bytes, const Header& header, double max_keys);

// The rotation taking the file's axes (GlobalSettings UpAxis, CoordAxis, each 0/1/2 for X/Y/Z, with
// signs +-1) to the engine's: engine X = coord, Y = up, Z = X x Y (always a proper rotation).
glm::dmat3 axis_basis(int up_axis, int up_sign, int coord_axis, int coord_sign);

}  // namespace chainshift::io::fbx_detail
