// chainshift retarget SOURCE TARGET -o OUT [--clip NAME | --all-clips] [--mapping F] [--settings F]
//                    [--fps N] [--threads N] [--device cpu|gpu|auto] [--weights ...] [--json] [rig options]
//
// Loads both characters, matches their chains (or reads a mapping file and uses it as is),
// retargets the selected source clips onto the target and writes the result: a glTF keeps the
// target's own asset and gains one animation per retargeted clip, named after the source clip
// (with a suffix, ".1", ".2", ..., when the target already has a clip of that name); a BVH holds
// the target skeleton and one clip. Nothing is written unless every clip succeeded, nothing that
// is an input of the run is ever overwritten, and the writers replace OUT atomically, so a failure
// leaves no output behind.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <set>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "chainshift/retarget.h"
#include "commands.h"
#include "common.h"
#include "device.h"
#include "rig_options.h"

namespace chainshift::cli {

namespace {

struct RetargetArgs {
  std::string source, target, output, clip, mapping, settings, weights, device = "auto";
  bool all_clips = false;
  bool json = false;
  float fps = -1.0f;  // < 0: not given
  int threads = 0;
  RigArgs source_rig, target_rig;
};

enum class OutputKind { kGltf, kBvh };

OutputKind output_kind(const std::string& path) {
  const std::string ext = lower(std::filesystem::path(path).extension().string());
  if (ext == ".glb" || ext == ".gltf") return OutputKind::kGltf;
  if (ext == ".bvh") return OutputKind::kBvh;
  throw Error(path + ": output must end in .glb, .gltf or .bvh");
}

struct ClipResult {
  std::string name;         // in the output
  std::string source_clip;  // in the source
  int frames = 0;
  std::vector<FootContact> contacts;  // the source's foot contacts (frames of the output)
};

void run_retarget(const RetargetArgs& a) {
  const OutputKind kind = output_kind(a.output);
  {
    const std::filesystem::path out(a.output);
    const std::filesystem::path folder = out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
    std::error_code ec;
    if (!std::filesystem::is_directory(folder, ec))
      throw Error(a.output + ": output folder '" + folder.string() + "' does not exist");
  }
  RunInputs inputs;
  inputs.add(a.source, "the source");
  inputs.add(a.target, "the target");
  inputs.add(a.mapping, "--mapping");
  inputs.add(a.settings, "--settings");
  a.source_rig.add_inputs(inputs, "-source");
  a.target_rig.add_inputs(inputs, "-target");
  const std::vector<std::string> output_files =
      kind == OutputKind::kGltf ? gltf_output_files(a.output, a.target) : std::vector<std::string>{a.output};
  for (const std::string& file : output_files) inputs.check_output(file, file == a.output ? "the output" : "the output's file");

  RetargetSettings settings = a.settings.empty() ? RetargetSettings{} : io::read_settings(a.settings).take();
  if (a.fps >= 0.0f) settings.fps = a.fps;

  const Character source = io::load_character(a.source).take();
  const Character target = io::load_character(a.target).take();
  std::shared_ptr<Character> source_reference, target_reference;
  Rig s = a.source_rig.build(source, source_reference);
  Rig t = a.target_rig.build(target, target_reference);
  const ChainMapping mapping =
      a.mapping.empty() ? match_chains(s, t, parse_weights(a.weights).take()) : io::read_mapping(a.mapping, s, t).take();
  // Only now are the target's chains final (a mapping file may redefine them).
  for (const std::string& name : io::settings_chains_unknown_to(settings, t)) {
    std::string known;
    for (const Chain& c : t.armature.chains) known += (known.empty() ? "" : ", ") + c.name;
    throw Error(a.settings + ": settings name unknown target chain '" + name + "' (" + a.target + " has: " + known + ")");
  }

  // The clips to retarget.
  if (source.clips.empty()) throw Error(a.source + ": has no clips to retarget");
  std::vector<const Clip*> clips;
  if (a.all_clips) {
    for (const Clip& c : source.clips) clips.push_back(&c);
  } else {
    clips.push_back(a.clip.empty() ? &source.clips[0] : &source.clips[find_clip_or_fail(source, a.source, a.clip)]);
  }
  if (kind == OutputKind::kBvh && clips.size() > 1)
    throw Error(a.output + ": a BVH file holds one clip, but " + std::to_string(clips.size()) +
                " are selected (use --clip NAME, or a .glb/.gltf output)");

  std::vector<std::string> notes;
  auto note = [&](const std::string& n) {
    if (std::find(notes.begin(), notes.end(), n) == notes.end()) notes.push_back(n);
  };
  for (const auto& n : source.notes) note(a.source + ": " + n);
  for (const auto& n : target.notes) note(a.target + ": " + n);
  int matched = 0;
  for (const ChainPair& p : mapping.pairs) {
    if (p.source_chain < 0) continue;
    ++matched;
    if (p.confidence < 0 && a.mapping.empty())
      note("target chain '" + t.armature.chains[p.target_chain].name + "' took source chain '" +
           s.armature.chains[p.source_chain].name + "', whose best target is another chain (confidence " +
           std::to_string(p.confidence) + ")");
  }

  // Plans and source frames of every clip, then one run on the device (on the GPU: one batch).
  const auto start = std::chrono::steady_clock::now();
  const std::unique_ptr<Device> device = open_device(a.device);
  const double device_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  std::vector<ClipWork> prepared;
  for (const Clip* clip : clips) {
    prepared.push_back(prepare_clip(s, t, mapping, settings, *clip, a.source, a.target).take());
    for (const auto& n : prepared.back().plan.notes) note(n);
  }
  std::vector<DeviceWork> work;
  append_work(prepared, &work);
  const auto run_start = std::chrono::steady_clock::now();
  std::vector<std::string> device_notes;
  std::vector<DenseClip> results_frames = device->run(work, a.threads, &device_notes).take();
  const double run_ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - run_start).count();
  for (const auto& n : device_notes) note(n);
  std::vector<std::pair<int, std::vector<FootContact>>> frames_and_contacts;
  for (ClipWork& w : prepared) frames_and_contacts.emplace_back(w.frames.frames, std::move(w.contacts));
  // The source frames and plans are done with: their memory serves the output's clips and buffer
  // instead of fresh pages (each fresh page is a page fault and a zeroed page).
  work.clear();
  prepared = {};

  std::vector<Clip> baked;
  DenseClip bvh_frames;
  std::vector<ClipResult> results;
  std::set<std::string> used_names;
  for (const Clip& c : target.clips) used_names.insert(c.name);
  for (size_t c = 0; c < clips.size(); ++c) {
    const Clip* clip = clips[c];
    std::string name = clip->name;
    if (kind == OutputKind::kGltf) {
      name = unique_clip_name(clip->name, used_names);
      if (name != clip->name)
        note("the output already has a clip named '" + clip->name + "': the retargeted one is named '" + name + "'");
      baked.push_back(clip_from_dense(target.skeleton, name, results_frames[c]));
      results_frames[c] = DenseClip{};  // likewise, for the writer
    } else {
      bvh_frames = std::move(results_frames[c]);
    }
    results.push_back({name, clip->name, frames_and_contacts[c].first, std::move(frames_and_contacts[c].second)});
  }
  if (kind == OutputKind::kGltf)
    io::write_gltf(target, baked, a.output).take();
  else
    io::write_bvh(target.skeleton, bvh_frames, a.output).take();

  if (a.json) {
    nlohmann::json j;
    j["source"] = a.source;
    j["target"] = a.target;
    j["output"] = a.output;
    j["mapping"] = nlohmann::json::array();
    for (const ChainPair& p : mapping.pairs)
      j["mapping"].push_back({{"target_chain", t.armature.chains[p.target_chain].name},
                              {"source_chain", p.source_chain >= 0 ? nlohmann::json(s.armature.chains[p.source_chain].name)
                                                                   : nlohmann::json(nullptr)},
                              {"score", p.score},
                              {"confidence", p.confidence}});
    j["clips"] = nlohmann::json::array();
    for (const ClipResult& r : results) {
      nlohmann::json contacts = nlohmann::json::array();
      for (const FootContact& c : r.contacts) contacts.push_back({{"foot", c.name}, {"first", c.first}, {"last", c.last}, {"slide", c.slide}});
      j["clips"].push_back({{"name", r.name}, {"source_clip", r.source_clip}, {"frames", r.frames}, {"contacts", contacts}});
    }
    j["retarget_ms"] = run_ms;  // every clip, on the device (one batch on the GPU)
    j["device"] = device->description();
    j["device_ms"] = device_ms;
    j["notes"] = notes;
    std::cout << j.dump(2) << "\n";
    return;
  }

  std::printf("%s -> %s: %d of %zu target chains matched%s\n", a.source.c_str(), a.target.c_str(), matched,
              mapping.pairs.size(), a.mapping.empty() ? "" : (" (mapping " + a.mapping + ")").c_str());
  for (const ChainPair& p : mapping.pairs)
    std::printf("  %-24s <- %-24s %6.3f %6.3f\n", t.armature.chains[p.target_chain].name.c_str(),
                p.source_chain >= 0 ? s.armature.chains[p.source_chain].name.c_str() : "-", p.score,
                p.source_chain >= 0 ? p.confidence : 0.0f);
  long long total_frames = 0;
  for (const ClipResult& r : results) {
    std::printf("clip %-28s %6d frames%s\n", r.name.c_str(), r.frames,
                r.name == r.source_clip ? "" : (" (source clip '" + r.source_clip + "')").c_str());
    total_frames += r.frames;
  }
  std::printf("retargeted %lld frames in %.1f ms on %s\n", total_frames, run_ms, device->description().c_str());
  std::printf("written to %s\n", a.output.c_str());
  for (const auto& n : notes) std::printf("note: %s\n", n.c_str());
}

}  // namespace

void register_retarget(CLI::App& app) {
  auto a = std::make_shared<RetargetArgs>();
  CLI::App* sub = app.add_subcommand("retarget", "Retarget the source's clips onto the target and write the result");
  add_input_options(sub);
  sub->add_option("source", a->source, "Source character or clip file (.bvh, .glb, .gltf, .fbx)")->required();
  sub->add_option("target", a->target, "Target character file (.glb, .gltf, .bvh, .fbx)")->required();
  sub->add_option("-o,--output", a->output,
                  "Output file: .glb/.gltf (the target's asset plus one animation per retargeted clip, named after "
                  "the source clip, NAME.1, NAME.2, ... when the target has a clip of that name) or .bvh (the target "
                  "skeleton, one clip); never one of the input files")
      ->required();
  auto* clip = sub->add_option("--clip", a->clip, "Source clip to retarget (default: the first)");
  auto* all = sub->add_flag("--all-clips", a->all_clips, "Retarget every source clip");
  clip->excludes(all);
  sub->add_option("--mapping", a->mapping, "Mapping JSON (from `chainshift match -o`, possibly edited): used as is");
  sub->add_option("--settings", a->settings, "Settings JSON: IK per chain, root motion, rest alignment, fps");
  sub->add_option("--fps", a->fps, "Output rate (overrides the settings; 0: the source clip's own frame times)")
      ->check(number_at_least(0.0, false));
  sub->add_option("--threads", a->threads, "Threads over frames (0: all cores)")->check(number_at_least(0.0, true));
  sub->add_option("--weights", a->weights, "Matching weights root=..,end=..,dir=..,median=..,length=..,name=..,min=..")
      ->check(weights_value());
  sub->add_option("--device", a->device,
                  "Where frames are evaluated: cpu, gpu (the Vulkan backend on any Vulkan device, lavapipe included; "
                  "none is an error) or auto (default: a hardware GPU when one exists, else the CPU; says which)")
      ->check(one_of({"cpu", "gpu", "auto"}));
  sub->add_flag("--json", a->json, "Print one JSON object: mapping, clips, device, notes");
  a->source_rig.add_to(sub, "-source", "source");
  a->target_rig.add_to(sub, "-target", "target");
  sub->callback([a] { run_retarget(*a); });
}

}  // namespace chainshift::cli
