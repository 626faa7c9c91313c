// Armature and mapping files.
#include <fstream>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "io_util.h"

namespace chainshift::io {

using nlohmann::json;

namespace {

json parse_file(const std::string& path) {
  const std::string text = read_file_limited(path, default_load_options().limits.max_file_bytes);
  try {
    return json::parse(text);
  } catch (const json::exception& e) {
    throw Error(path + ": not valid JSON: " + e.what());
  }
}

void only_keys(const std::string& path, const json& o, const std::string& where, const std::set<std::string>& allowed) {
  if (!o.is_object()) throw Error(path + ": " + where + " must be an object");
  for (const auto& [key, value] : o.items())
    if (!allowed.count(key)) throw Error(path + ": " + where + ": unknown key '" + key + "'");
}

std::string get_string(const std::string& path, const json& o, const std::string& key, const std::string& where) {
  if (!o.contains(key) || !o[key].is_string()) throw Error(path + ": " + where + ": '" + key + "' must be a string");
  return o[key].get<std::string>();
}

json chains_json(const Rig& rig) {
  json out = json::array();
  for (const Chain& c : rig.armature.chains) {
    json joints = json::array();
    for (int j : c.joints) joints.push_back(rig.skeleton->names[j]);
    json item = {{"name", c.name}, {"joints", joints}};
    if (c.virtual_end >= 0) item["virtual_end"] = rig.skeleton->names[c.virtual_end];
    out.push_back(item);
  }
  return out;
}

void read_chains(const std::string& path, const json& list, const std::string& side, Rig& rig) {
  if (!list.is_array()) throw Error(path + ": chains." + side + " must be an array");
  Armature arm = rig.armature;
  arm.chains.clear();
  for (size_t i = 0; i < list.size(); ++i) {
    const std::string where = "chains." + side + "[" + std::to_string(i) + "]";
    only_keys(path, list[i], where, {"name", "joints", "virtual_end"});
    Chain c;
    c.name = get_string(path, list[i], "name", where);
    if (!list[i].contains("joints") || !list[i]["joints"].is_array() || list[i]["joints"].empty())
      throw Error(path + ": " + where + ": 'joints' must be a non-empty array of joint names");
    for (const auto& name : list[i]["joints"]) {
      if (!name.is_string()) throw Error(path + ": " + where + ": joint names must be strings");
      const int j = rig.skeleton->find(name.get<std::string>());
      if (j < 0) throw Error(path + ": " + where + " ('" + c.name + "'): unknown " + side + " joint '" + name.get<std::string>() + "'");
      if (!c.joints.empty() && rig.skeleton->parents[j] != c.joints.back())
        throw Error(path + ": " + where + " ('" + c.name + "'): joint '" + name.get<std::string>() + "' is not a child of the joint before it");
      c.joints.push_back(j);
    }
    if (list[i].contains("virtual_end") && !list[i]["virtual_end"].is_null()) {
      const std::string v = get_string(path, list[i], "virtual_end", where);
      c.virtual_end = rig.skeleton->find(v);
      if (c.virtual_end < 0) throw Error(path + ": " + where + ": unknown " + side + " joint '" + v + "'");
    }
    arm.chains.push_back(std::move(c));
  }
  finalize_chains(*rig.skeleton, arm, path + " (" + side + " chains)").take();
  rig.armature = std::move(arm);
}

}  // namespace

Result<ArmatureEdits> read_armature_file(const std::string& path) {
  try {
    const json j = parse_file(path);
    only_keys(path, j, "armature file", {"chains", "controls", "attach", "rename"});
    ArmatureEdits e;
    if (j.contains("chains")) {
      if (!j["chains"].is_array()) throw Error(path + ": 'chains' must be an array");
      for (size_t i = 0; i < j["chains"].size(); ++i) {
        const json& c = j["chains"][i];
        const std::string where = "chains[" + std::to_string(i) + "]";
        only_keys(path, c, where, {"name", "root", "end"});
        e.chains.push_back({c.contains("name") ? get_string(path, c, "name", where) : "", get_string(path, c, "root", where),
                            get_string(path, c, "end", where)});
      }
    }
    if (j.contains("controls")) {
      if (!j["controls"].is_array()) throw Error(path + ": 'controls' must be an array of joint names");
      for (const auto& n : j["controls"]) {
        if (!n.is_string()) throw Error(path + ": 'controls' must be an array of joint names");
        e.controls.push_back(n.get<std::string>());
      }
    }
    for (const char* key : {"attach", "rename"}) {
      if (!j.contains(key)) continue;
      if (!j[key].is_object()) throw Error(path + ": '" + key + "' must be an object of name pairs");
      for (const auto& [k, v] : j[key].items()) {
        if (!v.is_string()) throw Error(path + ": '" + key + "." + k + "' must be a string");
        (std::string(key) == "attach" ? e.attach : e.rename).emplace_back(k, v.get<std::string>());
      }
    }
    return e;
  } catch (const Error& e) {
    return e;
  }
}

std::string mapping_to_json(const std::string& source_file, const Rig& source, const std::string& target_file,
                            const Rig& target, const ChainMapping& mapping) {
  json pairs = json::array();
  for (const ChainPair& p : mapping.pairs) {
    json item = {{"target_chain", target.armature.chains[p.target_chain].name}};
    item["source_chain"] = p.source_chain >= 0 ? json(source.armature.chains[p.source_chain].name) : json(nullptr);
    item["score"] = p.score;
    item["confidence"] = p.confidence;
    pairs.push_back(item);
  }
  json doc = {{"source", source_file}, {"target", target_file}, {"pairs", pairs},
              {"chains", {{"source", chains_json(source)}, {"target", chains_json(target)}}}};
  return doc.dump(2) + "\n";
}

Status write_mapping(const std::string& path, const std::string& source_file, const Rig& source,
                     const std::string& target_file, const Rig& target, const ChainMapping& mapping) {
  return write_file_atomically(path, mapping_to_json(source_file, source, target_file, target, mapping));
}

Result<ChainMapping> read_mapping(const std::string& path, Rig& source, Rig& target) {
  try {
    const json j = parse_file(path);
    only_keys(path, j, "mapping", {"source", "target", "pairs", "chains"});
    if (j.contains("chains")) {
      only_keys(path, j["chains"], "chains", {"source", "target"});
      if (j["chains"].contains("source")) read_chains(path, j["chains"]["source"], "source", source);
      if (j["chains"].contains("target")) read_chains(path, j["chains"]["target"], "target", target);
    }
    if (!j.contains("pairs") || !j["pairs"].is_array()) throw Error(path + ": 'pairs' must be an array");
    ChainMapping m;
    m.pairs.resize(target.armature.chains.size());
    for (size_t t = 0; t < m.pairs.size(); ++t) m.pairs[t].target_chain = static_cast<int>(t);
    std::set<int> used_sources;
    for (size_t i = 0; i < j["pairs"].size(); ++i) {
      const json& p = j["pairs"][i];
      const std::string where = "pairs[" + std::to_string(i) + "]";
      only_keys(path, p, where, {"target_chain", "source_chain", "score", "confidence"});
      const std::string tname = get_string(path, p, "target_chain", where);
      const int t = target.armature.find_chain(tname);
      if (t < 0) throw Error(path + ": " + where + ": unknown target chain '" + tname + "'");
      ChainPair& pair = m.pairs[t];
      if (p.contains("source_chain") && !p["source_chain"].is_null()) {
        const std::string sname = get_string(path, p, "source_chain", where);
        pair.source_chain = source.armature.find_chain(sname);
        if (pair.source_chain < 0) throw Error(path + ": " + where + ": unknown source chain '" + sname + "'");
        if (!used_sources.insert(pair.source_chain).second)
          throw Error(path + ": " + where + ": source chain '" + sname + "' is mapped twice");
      }
      if (p.contains("score") && p["score"].is_number()) pair.score = p["score"].get<float>();
      if (p.contains("confidence") && p["confidence"].is_number()) pair.confidence = p["confidence"].get<float>();
    }
    return m;
  } catch (const Error& e) {
    return e;
  }
}

}  // namespace chainshift::io
