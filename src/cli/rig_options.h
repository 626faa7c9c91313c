// Command-line options that say how to read one character's rig (armature file, control bones from a
// skinned file of the same rig, axis and unit overrides), shared by inspect, match and retarget.
#pragma once

#include <memory>
#include <string>

#include <CLI/CLI.hpp>

#include "chainshift/character.h"
#include "chainshift/matching.h"
#include "common.h"

namespace chainshift::cli {

// Adds --allow-outside-uris (glTF buffer and image URIs may point outside the model's folder) and
// --limits KEY=VALUE,... (io::parse_load_limits), which set io::default_load_options() for every file
// the command reads.
void add_input_options(CLI::App* app);

struct RigArgs {
  std::string armature_file;
  std::string controls_from;
  std::string up, forward;
  float units = 0.0f;
  bool keep_control_bones = false;

  // Adds --armature<suffix>, --controls-from<suffix>, --up<suffix>, --forward<suffix>, --units<suffix>.
  void add_to(CLI::App* app, const std::string& suffix, const std::string& who);

  // The files these options read (--armature<suffix>, --controls-from<suffix>), for RunInputs.
  void add_inputs(RunInputs& inputs, const std::string& suffix) const;

  // A Rig over `character`, which (and the returned reference skeleton holder) must outlive it.
  Rig build(const Character& character, std::shared_ptr<Character>& reference_holder) const;
};

}  // namespace chainshift::cli
