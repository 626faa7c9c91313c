// Character: a skeleton, its clips, and what export needs to write the asset back unchanged.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "chainshift/clip.h"
#include "chainshift/skeleton.h"

namespace chainshift {

enum class FileFormat { kGltf, kBvh, kFbx };

struct Character {
  std::string path;  // the file it was read from
  FileFormat format = FileFormat::kGltf;
  Skeleton skeleton;
  std::vector<Clip> clips;
  std::vector<std::string> notes;  // non-fatal findings (skin choice, frame-count mismatch, ...)
  // The parsed asset as the io layer keeps it (for glTF: the whole document, the chosen skin and
  // the joint -> node table), so a writer can put it back with every original element. Opaque here.
  std::shared_ptr<const void> asset;

  // Index of the clip with this name, or -1. An empty name picks the first clip.
  int find_clip(const std::string& name) const;
};

}  // namespace chainshift
