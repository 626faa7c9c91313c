// chainshift inspect FILE [--clip NAME] [--json]
#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "chainshift/armature.h"
#include "chainshift/canonical.h"
#include "chainshift/io.h"
#include "commands.h"
#include "common.h"
#include "rig_options.h"

namespace chainshift::cli {

namespace {

struct InspectOptions {
  std::string file;
  std::string clip;
  bool json = false;
};

int count_keyed_channels(const Clip& clip) { return static_cast<int>(clip.channels.size()); }

void run_inspect(const InspectOptions& o) {
  Character ch = io::load_character(o.file).take();
  const Skeleton& s = ch.skeleton;
  std::vector<const Clip*> clips;
  if (!o.clip.empty()) {
    clips.push_back(&ch.clips[find_clip_or_fail(ch, o.file, o.clip)]);
  } else {
    for (const Clip& c : ch.clips) clips.push_back(&c);
  }
  const float height = rest_height(s);
  const std::string units = ch.format == FileFormat::kGltf  ? "metres"
                            : ch.format == FileFormat::kFbx ? "metres (converted from the FBX file's units)"
                                                            : "file units (BVH states none)";
  int end_sites = 0;
  for (auto e : s.end_site) end_sites += e;
  const Armature arm = build_armature(ch).take();
  const CanonicalFrame frame = canonical_frame(s, arm);
  auto chain_joints = [&](const Chain& c) {
    std::vector<std::string> names;
    for (int j : c.nodes()) names.push_back(s.names[j]);
    return names;
  };

  if (o.json) {
    nlohmann::json j;
    j["file"] = o.file;
    j["format"] = ch.format == FileFormat::kGltf ? "gltf" : ch.format == FileFormat::kFbx ? "fbx" : "bvh";
    j["joints"] = nlohmann::json::array();
    for (int i = 0; i < s.joint_count(); ++i)
      j["joints"].push_back({{"name", s.names[i]},
                             {"parent", s.parents[i] < 0 ? nlohmann::json(nullptr) : nlohmann::json(s.names[s.parents[i]])},
                             {"deforms", s.deforms[i] != 0},
                             {"end_site", s.end_site[i] != 0}});
    j["joint_count"] = s.joint_count() - end_sites;
    j["end_sites"] = end_sites;
    j["root"] = s.names[0];
    j["up"] = "+Y";
    j["units"] = units;
    j["height"] = height;
    j["clips"] = nlohmann::json::array();
    for (const Clip* c : clips)
      j["clips"].push_back({{"name", c->name},
                            {"channels", count_keyed_channels(*c)},
                            {"frames", c->frame_times.size()},
                            {"fps", c->nominal_fps()},
                            {"duration", c->duration}});
    j["chains"] = nlohmann::json::array();
    for (const Chain& c : arm.chains)
      j["chains"].push_back({{"name", c.name},
                             {"joints", chain_joints(c)},
                             {"virtual_end", c.virtual_end >= 0 ? nlohmann::json(s.names[c.virtual_end]) : nlohmann::json(nullptr)},
                             {"parent", c.parent_chain >= 0 ? nlohmann::json(arm.chains[c.parent_chain].name) : nlohmann::json(nullptr)},
                             {"length", c.length}});
    j["pelvis"] = s.names[arm.pelvis];
    j["attached"] = nlohmann::json::object();  // limb joint -> the joint it hangs from instead of its parent
    for (size_t k = 0; k < arm.attach_parent.size(); ++k)
      if (arm.attach_parent[k] >= 0) j["attached"][s.names[k]] = s.names[arm.attach_parent[k]];
    j["canonical"] = {{"up", {frame.up.x, frame.up.y, frame.up.z}},
                      {"forward", {frame.forward.x, frame.forward.y, frame.forward.z}},
                      {"left", {frame.left.x, frame.left.y, frame.left.z}},
                      {"height", frame.height},
                      {"forward_from_cue", frame.forward_from_cue},
                      {"symmetry_cost", frame.symmetry_cost},
                      {"facing_votes", nlohmann::json::object()}};
    for (const auto& [cue, vote] : frame.facing_votes) j["canonical"]["facing_votes"][cue] = vote;
    j["notes"] = ch.notes;
    std::cout << j.dump(2) << "\n";
    return;
  }

  std::printf("%s (%s)\n", o.file.c_str(), ch.format == FileFormat::kGltf ? "glTF" : ch.format == FileFormat::kFbx ? "FBX" : "BVH");
  std::printf("joints: %d (+%d End Sites), root '%s', up +Y, units %s, height %.4g\n", s.joint_count() - end_sites,
              end_sites, s.names[0].c_str(), units.c_str(), height);
  if (!s.ancestors.empty()) {
    std::printf("above the root:");
    for (const auto& a : s.ancestors) std::printf(" '%s'", a.name.c_str());
    std::printf("\n");
  }
  std::vector<int> depth(s.joint_count(), 0);
  for (int i = 0; i < s.joint_count(); ++i) {
    if (s.parents[i] >= 0) depth[i] = depth[s.parents[i]] + 1;
    constexpr int kMaxIndent = 32;  // deeper joints print their depth: the output stays proportional to the joint count
    const std::string deep = depth[i] > kMaxIndent ? "[depth " + std::to_string(depth[i]) + "] " : "";
    std::printf("  %*s%s%s%s%s\n", 2 * std::min(depth[i], kMaxIndent), "", deep.c_str(), s.names[i].c_str(),
                s.end_site[i] ? " (End Site)" : "", (s.has_meshes && !s.deforms[i] && !s.end_site[i]) ? " (deforms nothing)" : "");
  }
  std::printf("clips: %zu\n", clips.size());
  for (const Clip* c : clips)
    std::printf("  %-28s channels %3d  frames %5zu  fps %6.2f  duration %.4f s\n", c->name.c_str(),
                count_keyed_channels(*c), c->frame_times.size(), c->nominal_fps(), c->duration);
  std::printf("chains: %zu (pelvis '%s'), facing (%.2f, %.2f, %.2f)%s\n", arm.chains.size(), s.names[arm.pelvis].c_str(),
              frame.forward.x, frame.forward.y, frame.forward.z, frame.forward_from_cue ? "" : " (file convention)");
  for (const Chain& c : arm.chains) {
    std::printf("  %-24s |C| %8.4g  ", c.name.c_str(), c.length);
    for (const auto& name : chain_joints(c)) std::printf(" %s", name.c_str());
    if (c.virtual_end >= 0) std::printf("  (virtual end)");
    if (arm.attach_parent.size() > static_cast<size_t>(c.joints[0]) && arm.attach_parent[c.joints[0]] >= 0)
      std::printf("  (attached to %s: the offset to %s is no bone)", s.names[arm.attach_parent[c.joints[0]]].c_str(),
                  s.names[s.parents[c.joints[0]]].c_str());
    std::printf("\n");
  }
  for (const auto& n : ch.notes) std::printf("note: %s\n", n.c_str());
  std::printf("facing votes (heights, + = the facing shown):");
  for (const auto& [cue, vote] : frame.facing_votes) std::printf(" %s %+.3f", cue.c_str(), vote);
  std::printf("; mirror cost %.4f\n", frame.symmetry_cost);
  for (const auto& n : frame.notes) std::printf("note: %s\n", n.c_str());
}

}  // namespace

void register_inspect(CLI::App& app) {
  auto opts = std::make_shared<InspectOptions>();
  CLI::App* sub = app.add_subcommand("inspect", "Show a character's skeleton, clips and chains");
  add_input_options(sub);
  sub->add_option("file", opts->file, "glTF (.gltf/.glb) or BVH file")->required();
  sub->add_option("--clip", opts->clip, "Show only this clip");
  sub->add_flag("--json", opts->json, "Print one JSON object");
  sub->callback([opts] { run_inspect(*opts); });
}

}  // namespace chainshift::cli
