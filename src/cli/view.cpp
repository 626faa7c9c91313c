// chainshift view SOURCE TARGET [--clip NAME] [--mapping F] [--settings F] [--weights ...] [--size WxH]
//                [--samples N] [--script FILE] [--validation] [rig options]
//
// The interactive window (src/view): source and target side by side, playing, with live controls
// over the mapping and the settings, and buttons that save both files and bake the clip. Loads and
// matches as `retarget` does; the retarget it shows is the one `retarget --device cpu` writes with
// the saved files.
#ifdef CHAINSHIFT_WITH_VIEW

#include <memory>

#include "chainshift/io.h"
#include "commands.h"
#include "common.h"
#include "rig_options.h"
#include "session.h"
#include "window.h"

namespace chainshift::cli {

namespace {

struct ViewArgs {
  std::string source, target, clip, mapping, settings, weights, script, size = "1280x720";
  bool validation = false;
  int samples = 0;  // not given: 4, or 1 on a CPU device
  RigArgs source_rig, target_rig;
};

void run_view(const ViewArgs& a) {
  const PixelSize size = parse_size(a.size, "1280x720");
  RunInputs inputs;
  inputs.add(a.source, "the source");
  inputs.add(a.target, "the target");
  inputs.add(a.mapping, "--mapping");
  inputs.add(a.settings, "--settings");
  inputs.add(a.script, "--script");
  a.source_rig.add_inputs(inputs, "-source");
  a.target_rig.add_inputs(inputs, "-target");

  const RetargetSettings settings = a.settings.empty() ? RetargetSettings{} : io::read_settings(a.settings).take();
  const Character source = io::load_character(a.source).take();
  const Character target = io::load_character(a.target).take();
  if (source.clips.empty()) throw Error(a.source + ": has no clips to play");
  const int clip = a.clip.empty() ? 0 : find_clip_or_fail(source, a.source, a.clip);
  std::shared_ptr<Character> source_reference, target_reference;
  Rig s = a.source_rig.build(source, source_reference);
  Rig t = a.target_rig.build(target, target_reference);
  const MatchWeights weights = parse_weights(a.weights).take();
  ChainMapping mapping = a.mapping.empty() ? match_chains(s, t, weights) : io::read_mapping(a.mapping, s, t).take();
  for (const std::string& name : io::settings_chains_unknown_to(settings, t))
    throw Error(a.settings + ": settings name unknown target chain '" + name + "'");

  view::Session session(source, target, std::move(s), std::move(t), {a.source, a.target, a.mapping, a.settings}, std::move(inputs));
  session.weights = weights;
  session.mapping = std::move(mapping);
  session.settings = settings;
  session.clip = clip;
  view::WindowOptions options;
  options.width = size.width;
  options.height = size.height;
  options.script = a.script;
  options.validation = a.validation;
  options.samples = a.samples;
  view::run_window(session, options);
}

}  // namespace

void register_view(CLI::App& app) {
  auto a = std::make_shared<ViewArgs>();
  CLI::App* sub = app.add_subcommand("view", "Open a window: source and target playing side by side, live tuning, save and bake");
  add_input_options(sub);
  sub->add_option("source", a->source, "Source clip file")->required();
  sub->add_option("target", a->target, "Target character file")->required();
  sub->add_option("--clip", a->clip, "Source clip to play first (default: the first)");
  sub->add_option("--mapping", a->mapping, "Mapping JSON (from `chainshift match -o`) to start from");
  sub->add_option("--settings", a->settings, "Settings JSON to start from");
  sub->add_option("--weights", a->weights, "root=..,end=..,dir=..,median=..,length=..,name=..,min=..")->check(weights_value());
  sub->add_option("--size", a->size, "Window size, WIDTHxHEIGHT (default 1280x720)");
  sub->add_option("--script", a->script,
                  "Run the UI actions of FILE (set, pair, weights, frame, advance, screenshot, save-mapping, save-settings, "
                  "bake, bake-all, bench, quit; see src/view/script.h) instead of waiting for a user");
  sub->add_option("--samples", a->samples, "MSAA samples of the 3D views: 1, 2, 4 or 8, lowered to what the device has (default: 4, or 1 on a CPU "
                  "implementation of Vulkan such as lavapipe, where 4 costs 3x the time)")
      ->check(one_of({"1", "2", "4", "8"}));
  sub->add_flag("--validation", a->validation, "Vulkan validation layer on; any message fails the run (exit code 1)");
  a->source_rig.add_to(sub, "-source", "source");
  a->target_rig.add_to(sub, "-target", "target");
  sub->callback([a] { run_view(*a); });
}

}  // namespace chainshift::cli

#endif  // CHAINSHIFT_WITH_VIEW
