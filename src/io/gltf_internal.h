// What the glTF reader keeps for the writer. Internal to src/io.
#pragma once

#include <string>
#include <vector>

#include <tiny_gltf.h>

namespace chainshift::io {

struct GltfAsset {
  tinygltf::Model model;
  int skin = -1;                    // the skin the skeleton was built from (-1: none)
  std::vector<int> joint_nodes;     // skeleton joint -> node index
  std::vector<int> ancestor_nodes;  // Skeleton::ancestors[i] -> node index
};

// The loader/writer callbacks that keep images byte for byte (no decoding, no re-encoding).
bool keep_image_bytes(tinygltf::Image* image, int index, std::string* err, std::string* warn, int, int,
                      const unsigned char* bytes, int size, void*);

}  // namespace chainshift::io
