// chainshift view's state: see session.h.
#include "session.h"

#include <algorithm>
#include <filesystem>
#include <set>
#include <utility>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"

namespace chainshift::view {

Session::Session(const Character& source, const Character& target, Rig source_rig, Rig target_rig, SessionFiles files,
                 cli::RunInputs inputs)
    : source_(source),
      target_(target),
      source_rig_(std::move(source_rig)),
      target_rig_(std::move(target_rig)),
      files_(std::move(files)),
      inputs_(std::move(inputs)),
      device_(make_cpu_device()) {}

void Session::rematch() { mapping = match_chains(source_rig_, target_rig_, weights); }

void Session::set_pair(int target_chain, int source_chain) {
  ChainPair& p = mapping.pairs.at(static_cast<size_t>(target_chain));
  p.source_chain = source_chain;
  p.score = 0.0f;
  p.confidence = 0.0f;
  if (source_chain < 0) return;
  float best_other = -1e30f;
  const int n = static_cast<int>(source_rig_.armature.chains.size());
  for (int c = 0; c < n; ++c) {
    const float score = chain_score(source_rig_, c, target_rig_, target_chain, weights);
    if (c == source_chain) p.score = score;
    else best_other = std::max(best_other, score);
  }
  p.confidence = n > 1 ? p.score - best_other : p.score;
}

bool Session::drop_pair(const PairDrag& drag, int onto_target) {
  if (onto_target >= 0) {
    set_pair(onto_target, drag.source_chain);
    return true;
  }
  if (drag.from_target < 0) return false;
  set_pair(drag.from_target, -1);
  return true;
}

Status Session::set_setting(const std::string& pointer, const std::string& value) {
  try {
    nlohmann::json doc = nlohmann::json::parse(io::settings_to_json(settings));
    doc[nlohmann::json::json_pointer(pointer)] = nlohmann::json::parse(value);
    Result<RetargetSettings> s = io::parse_settings("setting " + pointer, doc.dump());
    if (!s) return s.error();
    settings = std::move(s).take();
    return ok_status();
  } catch (const nlohmann::json::exception& e) {
    return Error("setting " + pointer + " = " + value + ": " + e.what());
  }
}

const ChainSettings& Session::chain_settings(int target_chain) const {
  return settings.for_chain(target_rig_.armature.chains.at(static_cast<size_t>(target_chain)).name);
}

ChainSettings& Session::edit_chain(int target_chain) {
  const std::string& name = target_rig_.armature.chains.at(static_cast<size_t>(target_chain)).name;
  auto it = settings.chains.find(name);
  if (it == settings.chains.end()) it = settings.chains.emplace(name, settings.defaults).first;
  return it->second;
}

Status Session::update() {
  Result<ClipWork> work = prepare_clip(source_rig_, target_rig_, mapping, settings, source_.clips.at(static_cast<size_t>(clip)),
                                       files_.source, files_.target);
  if (!work) return work.error();
  ClipWork w = std::move(work).take();
  std::vector<ClipWork> one;
  one.push_back(std::move(w));
  std::vector<DeviceWork> items;
  append_work(one, &items);
  Result<std::vector<DenseClip>> out = device_->run(items, 0, nullptr);
  if (!out) return out.error();
  work_ = std::move(one[0]);
  result_ = std::move(out.value()[0]);
  ++revision_;
  return ok_status();
}

Status Session::save_mapping(const std::string& path) const {
  try {
    inputs_.check_output(path, "the mapping");
  } catch (const Error& e) {
    return e;
  }
  return io::write_mapping(path, files_.source, source_rig_, files_.target, target_rig_, mapping);
}

Status Session::save_settings(const std::string& path) const {
  try {
    inputs_.check_output(path, "the settings");
  } catch (const Error& e) {
    return e;
  }
  return io::write_settings_file(path, settings);
}

Status Session::bake(const std::string& path, bool all_clips) const {
  const std::string ext = cli::lower(std::filesystem::path(path).extension().string());
  if (ext != ".glb" && ext != ".gltf" && ext != ".bvh") return Error(path + ": output must end in .glb, .gltf or .bvh");
  if (ext == ".bvh" && all_clips && source_.clips.size() > 1)
    return Error(path + ": a BVH file holds one clip, but the source has " + std::to_string(source_.clips.size()));
  if (result_.frames == 0) return Error(path + ": nothing retargeted yet");
  try {
    const std::vector<std::string> outputs = ext == ".bvh" ? std::vector<std::string>{path} : cli::gltf_output_files(path, files_.target);
    for (const std::string& file : outputs) inputs_.check_output(file, file == path ? "the output" : "the output's file");
  } catch (const Error& e) {
    return e;
  }
  if (ext == ".bvh") return io::write_bvh(target_.skeleton, result_, path);
  // Every clip: retargeted here as `retarget --all-clips` does (one run of the CPU device); the
  // current one is what the window shows.
  std::vector<int> clips;
  if (all_clips)
    for (size_t c = 0; c < source_.clips.size(); ++c) clips.push_back(static_cast<int>(c));
  else
    clips.push_back(clip);
  std::vector<DenseClip> frames;
  if (all_clips) {
    std::vector<ClipWork> works;
    for (int c : clips) {
      Result<ClipWork> w = prepare_clip(source_rig_, target_rig_, mapping, settings, source_.clips[static_cast<size_t>(c)], files_.source,
                                        files_.target);
      if (!w) return w.error();
      works.push_back(std::move(w).take());
    }
    std::vector<DeviceWork> items;
    append_work(works, &items);
    Result<std::vector<DenseClip>> out = device_->run(items, 0, nullptr);
    if (!out) return out.error();
    frames = std::move(out).take();
  }
  // Named as `retarget` names them: each source clip's name, with a suffix when the output already
  // has a clip of it.
  std::set<std::string> used;
  for (const Clip& c : target_.clips) used.insert(c.name);
  std::vector<Clip> baked;
  for (size_t k = 0; k < clips.size(); ++k) {
    const std::string name = cli::unique_clip_name(source_.clips[static_cast<size_t>(clips[k])].name, used);
    baked.push_back(clip_from_dense(target_.skeleton, name, all_clips ? frames[k] : result_));
  }
  return io::write_gltf(target_, baked, path);
}

}  // namespace chainshift::view
