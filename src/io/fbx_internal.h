// Internals of the FBX reader, exposed for the tests only.
#pragma once

#include <string>
#include <string_view>

#include <glm/glm.hpp>

namespace chainshift::io::fbx_detail {

struct Header {
  bool binary = false;
  int version = 0;  // 7400 for FBX 7.4; 0 when an ASCII file states none
};

// Binary ("Kaydara FBX Binary  \0" + version) or ASCII (a header block naming FBXHeaderExtension);
// FBX 7.x only. Throws Error naming `file` otherwise, before assimp sees the bytes.
Header check_header(const std::string& file, std::string_view bytes);

// The rotation taking the file's axes (GlobalSettings UpAxis, CoordAxis, each 0/1/2 for X/Y/Z, with
// signs +-1) to the engine's: engine X = coord, Y = up, Z = X x Y (always a proper rotation).
glm::dmat3 axis_basis(int up_axis, int up_sign, int coord_axis, int coord_sign);

}  // namespace chainshift::io::fbx_detail
