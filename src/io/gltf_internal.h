// What the glTF reader keeps for the writer. Internal to src/io.
#pragma once

#include <filesystem>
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

// Writes `m` as a .glb: the bytes of TinyGLTF::WriteGltfSceneToStream(m, out, prettyPrint=false,
// writeBinary=true) with an image writer that writes nothing (a .glb embeds its images; every URI
// left stays as it is), in one pass: the BIN chunk goes from buffer 0 straight to the file, where
// tinygltf copies it into a second buffer and the whole file through a growing string stream. False
// when the file cannot be written completely (write_file_checked). tests/io/glb_writer_tests.cpp
// holds it to tinygltf's bytes on the bundled glTF files.
bool write_glb(const tinygltf::Model& m, const std::filesystem::path& file);

}  // namespace chainshift::io
