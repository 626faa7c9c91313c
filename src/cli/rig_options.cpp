#include "rig_options.h"

#include "chainshift/io.h"

namespace chainshift::cli {

void add_input_options(CLI::App* app) {
  app->add_flag_callback(
      "--allow-outside-uris", [] { io::default_load_options().allow_outside_uris = true; },
      "Let a glTF's buffer and image URIs name files outside the model's folder (off: such a URI is an error)");
  // Checked by the validator (a bad value is a usage error), applied by the callback.
  app->add_option_function<std::string>(
         "--limits", [](const std::string& text) {
           io::LoadLimits& limits = io::default_load_options().limits;
           limits = io::parse_load_limits(text, limits).take();
         },
         "What a file read may hold, KEY=VALUE,... (any subset; a refused file names the limit it passed). "
         "Defaults: " + io::format_load_limits(io::LoadLimits{}) +
             " (bytes may end in K, M or G; duration_s in seconds)")
      ->check(CLI::Validator(
          [](std::string& text) -> std::string {
            const auto parsed = io::parse_load_limits(text);
            if (parsed.ok()) return "";
            const std::string m = parsed.error().what(), prefix = "--limits: ";
            return m.rfind(prefix, 0) == 0 ? m.substr(prefix.size()) : m;
          },
          "KEY=VALUE,..."));
}

void RigArgs::add_to(CLI::App* app, const std::string& suffix, const std::string& who) {
  app->add_option("--armature" + suffix, armature_file, "Armature JSON file editing the " + who + "'s chains");
  app->add_option("--controls-from" + suffix, controls_from,
                  "Skinned file of the same rig: joints it lacks or does not deform are the " + who + "'s control bones");
  app->add_option("--up" + suffix, up, "The " + who + "'s up axis (+X, -Y, +Z, ...); default +Y")->check(axis_value());
  app->add_option("--forward" + suffix, forward, "The " + who + "'s facing axis; default: detected")->check(axis_value());
  app->add_option("--units" + suffix, units, "Metres per file unit of the " + who + " (reporting only)")
      ->check(number_at_least(0.0, false));
  app->add_flag("--keep-control-bones" + suffix, keep_control_bones, "Do not skip the " + who + "'s control bones");
}

void RigArgs::add_inputs(RunInputs& inputs, const std::string& suffix) const {
  inputs.add(armature_file, "--armature" + suffix);
  inputs.add(controls_from, "--controls-from" + suffix);
}

Rig RigArgs::build(const Character& character, std::shared_ptr<Character>& reference_holder) const {
  ArmatureOptions ao;
  ao.skip_control_bones = !keep_control_bones;
  if (!armature_file.empty()) ao.edits = io::read_armature_file(armature_file).take();
  if (!controls_from.empty()) {
    reference_holder = std::make_shared<Character>(io::load_character(controls_from).take());
    ao.reference = &reference_holder->skeleton;
  }
  CanonicalOptions co;
  if (!up.empty()) {
    co.up = parse_axis(up);
    if (!co.up) throw UsageError("--up: '" + up + "' is not an axis (use +X, -Y, +Z, ...)");
  }
  if (!forward.empty()) {
    co.forward = parse_axis(forward);
    if (!co.forward) throw UsageError("--forward: '" + forward + "' is not an axis (use +X, -Y, +Z, ...)");
  }
  if (units > 0.0f) co.units = units;
  return make_rig(character, ao, co).take();
}

}  // namespace chainshift::cli
