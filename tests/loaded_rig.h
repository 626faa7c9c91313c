// A bundled character read and rigged for the retargeting tests (core and GPU): the file from
// tests/data, and for a clip-only file the skinned file of the same rig whose weights tell the
// control bones.
#pragma once

#include <memory>
#include <string>

#include "chainshift/io.h"
#include "chainshift/matching.h"

namespace chainshift::testing {

struct Loaded {
  Character character;
  Character reference;  // the skinned file of the same rig, when the character has no meshes
  Rig rig;
};

inline std::unique_ptr<Loaded> load(const std::string& file, const std::string& reference = "") {
  auto l = std::make_unique<Loaded>();
  l->character = io::load_character(std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + file).take();
  ArmatureOptions ao;
  if (!reference.empty()) {
    l->reference = io::load_character(std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + reference).take();
    ao.reference = &l->reference.skeleton;
  }
  l->rig = make_rig(l->character, ao).take();
  return l;
}

}  // namespace chainshift::testing
