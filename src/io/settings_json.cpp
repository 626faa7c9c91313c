// Retarget settings files (JSON): defaults, per-chain overrides, root motion, rest alignment, rate.
#include <charconv>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>
#include <utility>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "io_util.h"

namespace chainshift::io {

using nlohmann::json;

namespace {

// Reads one settings document; every message starts with the file name and the key path.
class SettingsReader {
 public:
  explicit SettingsReader(std::string path) : path_(std::move(path)) {}

  RetargetSettings read(const json& doc) const {
    if (!doc.is_object()) fail("", "the settings must be a JSON object");
    for (const auto& [key, value] : doc.items())
      if (key != "defaults" && key != "chains" && key != "root_motion" && key != "rest_alignment" && key != "fps" && key != "contacts")
        fail(key, "unknown key (expected defaults, chains, root_motion, rest_alignment, fps or contacts)");
    RetargetSettings s;
    // Defaults first, whatever their place in the file, so every chain resolves onto them.
    if (doc.contains("defaults")) s.defaults = chain_settings(doc["defaults"], "defaults", ChainSettings{});
    if (doc.contains("chains")) {
      const json& chains = doc["chains"];
      if (!chains.is_object()) fail("chains", "must be an object of target chain names");
      for (const auto& [name, value] : chains.items()) {
        if (name.empty()) fail("chains", "a chain name is empty");
        s.chains[name] = chain_settings(value, "chains." + name, s.defaults);
      }
    }
    if (doc.contains("root_motion")) s.root = root_motion(doc["root_motion"]);
    if (doc.contains("rest_alignment")) {
      const std::string v = string_of(doc["rest_alignment"], "rest_alignment");
      if (v == "align") s.alignment = RestAlignment::kAlign;
      else if (v == "none") s.alignment = RestAlignment::kNone;
      else fail("rest_alignment", "unknown rest alignment '" + v + "' (expected align or none)");
    }
    if (doc.contains("contacts")) contacts(doc["contacts"], s);
    if (doc.contains("fps")) {
      s.fps = number_of(doc["fps"], "fps");
      if (s.fps < 0.0f) fail("fps", "must be 0 (the source's own frame times) or positive");
    }
    return s;
  }

 private:
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(path_ + ": " + (where.empty() ? "" : where + ": ") + what);
  }

  std::string string_of(const json& v, const std::string& where) const {
    if (!v.is_string()) fail(where, "must be a string, not " + std::string(v.type_name()));
    return v.get<std::string>();
  }

  float number_of(const json& v, const std::string& where) const {
    if (!v.is_number()) fail(where, "must be a number, not " + std::string(v.type_name()));
    const double d = v.get<double>();
    if (!std::isfinite(d) || std::abs(d) > std::numeric_limits<float>::max()) fail(where, "must be a finite number");
    return static_cast<float>(d);
  }

  ChainSettings chain_settings(const json& o, const std::string& where, ChainSettings c) const {
    if (!o.is_object()) fail(where, "must be an object");
    for (const auto& [key, value] : o.items()) {
      const std::string at = where + "." + key;
      if (key == "ik") {
        const std::string v = string_of(value, at);
        if (v == "auto") c.ik = IkMode::kAuto;
        else if (v == "on") c.ik = IkMode::kOn;
        else if (v == "off") c.ik = IkMode::kOff;
        else fail(at, "unknown ik mode '" + v + "' (expected auto, on or off)");
      } else if (key == "solver") {
        const std::string v = string_of(value, at);
        if (v == "fabrik") c.solver = Solver::kFabrik;
        else if (v == "ccd") c.solver = Solver::kCcd;
        else if (v == "jacobian") c.solver = Solver::kJacobian;
        else fail(at, "unknown solver '" + v + "' (expected fabrik, ccd or jacobian)");
      } else if (key == "iterations") {
        if (!value.is_number_integer()) fail(at, "must be an integer, not " + std::string(value.type_name()));
        const auto n = value.get<long long>();
        if (n <= 0 || n > 1000000) fail(at, "must be between 1 and 1000000, not " + std::to_string(n));
        c.iterations = static_cast<int>(n);
      } else if (key == "tolerance") {
        c.tolerance = number_of(value, at);
        if (c.tolerance <= 0.0f) fail(at, "must be positive (a fraction of the chain length)");
      } else if (key == "d") {
        c.d = number_of(value, at);
      } else if (key == "anchor") {
        const std::string v = string_of(value, at);
        if (v == "auto") c.anchor = Anchor::kAuto;
        else if (v == "relative") c.anchor = Anchor::kRelative;
        else if (v == "world") c.anchor = Anchor::kWorld;
        else if (v == "floor") c.anchor = Anchor::kFloor;
        else if (v == "contact") c.anchor = Anchor::kContact;
        else fail(at, "unknown anchor '" + v + "' (expected auto, relative, world, floor or contact)");
      } else if (key == "plant" || key == "toe_floor") {
        if (!value.is_boolean()) fail(at, "must be true or false, not " + std::string(value.type_name()));
        (key == "plant" ? c.plant : c.toe_floor) = value.get<bool>();
      } else if (key == "blend_frames") {
        if (!value.is_number_integer()) fail(at, "must be an integer, not " + std::string(value.type_name()));
        const auto n = value.get<long long>();
        if (n < 0 || n > 1000) fail(at, "must be between 0 and 1000, not " + std::to_string(n));
        c.blend_frames = static_cast<int>(n);
      } else {
        fail(at, "unknown key (expected ik, solver, iterations, tolerance, d, anchor, plant, blend_frames or toe_floor)");
      }
    }
    return c;
  }

  // "contacts": {"detect": {"height", "release_height", "speed", "release_speed", "min_duration"},
  //              "clips": {"<source clip>": [{"foot": "<source joint>", "first": frame, "last": frame}]}}
  void contacts(const json& o, RetargetSettings& s) const {
    if (!o.is_object()) fail("contacts", "must be an object");
    for (const auto& [key, value] : o.items()) {
      const std::string at = "contacts." + key;
      if (key == "detect") {
        if (!value.is_object()) fail(at, "must be an object");
        for (const auto& [k, v] : value.items()) {
          const std::string here = at + "." + k;
          float* field = k == "height" ? &s.contacts.height : k == "release_height" ? &s.contacts.release_height
                       : k == "speed" ? &s.contacts.speed : k == "release_speed" ? &s.contacts.release_speed
                       : k == "min_duration" ? &s.contacts.min_duration : nullptr;
          if (!field) fail(here, "unknown key (expected height, release_height, speed, release_speed or min_duration)");
          *field = number_of(v, here);
          if (*field < 0.0f) fail(here, "must not be negative");
        }
        if (s.contacts.release_height < s.contacts.height) fail(at, "release_height must not be below height");
        if (s.contacts.release_speed < s.contacts.speed) fail(at, "release_speed must not be below speed");
      } else if (key == "clips") {
        if (!value.is_object()) fail(at, "must be an object of source clip names");
        for (const auto& [clip, list] : value.items()) {
          const std::string here = at + "." + clip;
          if (!list.is_array()) fail(here, "must be an array of {foot, first, last}");
          std::vector<GivenContact>& out = s.given_contacts[clip];
          for (size_t i = 0; i < list.size(); ++i) {
            const std::string item = here + "[" + std::to_string(i) + "]";
            const json& c = list[i];
            if (!c.is_object()) fail(item, "must be an object {foot, first, last}");
            GivenContact g;
            for (const auto& [k, v] : c.items()) {
              if (k == "foot") {
                g.foot = string_of(v, item + ".foot");
              } else if (k == "first" || k == "last") {
                if (!v.is_number_integer()) fail(item + "." + k, "must be a frame number, not " + std::string(v.type_name()));
                const auto n = v.get<long long>();
                if (n < 0 || n > std::numeric_limits<int>::max()) fail(item + "." + k, "must be a frame number (0 or more)");
                (k == "first" ? g.first : g.last) = static_cast<int>(n);
              } else if (k != "slide") {  // retarget --json lists it: a copied list reads back
                fail(item + "." + k, "unknown key (expected foot, first or last)");
              }
            }
            if (!c.contains("foot") || !c.contains("first") || !c.contains("last")) fail(item, "needs foot, first and last");
            if (g.last < g.first) fail(item, "last comes before first");
            out.push_back(g);
          }
        }
      } else {
        fail(at, "unknown key (expected detect or clips)");
      }
    }
  }

  RootMotionSettings root_motion(const json& o) const {
    if (!o.is_object()) fail("root_motion", "must be an object");
    RootMotionSettings r;
    for (const auto& [key, value] : o.items()) {
      const std::string at = "root_motion." + key;
      if (key == "floor") {
        const std::string v = string_of(value, at);
        if (v == "auto") r.floor = FloorMode::kAuto;
        else if (v == "world") r.floor = FloorMode::kWorld;
        else if (v == "clip") r.floor = FloorMode::kClip;
        else fail(at, "unknown floor mode '" + v + "' (expected auto, world or clip)");
      } else if (key == "horizontal_scale" || key == "vertical_scale") {
        const float v = number_of(value, at);
        if (v < 0.0f) fail(at, "must not be negative");
        (key == "horizontal_scale" ? r.horizontal_scale : r.vertical_scale) = v;
      } else if (key == "in_place" || key == "foot_contact" || key == "follow_plants" || key == "level_hips") {
        if (!value.is_boolean()) fail(at, "must be true or false, not " + std::string(value.type_name()));
        (key == "in_place"       ? r.in_place
         : key == "foot_contact" ? r.foot_contact
         : key == "level_hips"   ? r.level_hips
                                 : r.follow_plants) = value.get<bool>();
      } else {
        fail(at, "unknown key (expected floor, horizontal_scale, vertical_scale, in_place, foot_contact, follow_plants or level_hips)");
      }
    }
    return r;
  }

  std::string path_;
};

}  // namespace

Result<RetargetSettings> parse_settings(const std::string& path, const std::string& text) {
  json doc;
  try {
    doc = json::parse(text);
  } catch (const json::exception& e) {
    return Error(path + ": not valid JSON: " + e.what());
  }
  try {
    return SettingsReader(path).read(doc);
  } catch (const Error& e) {
    return e;
  }
}

Result<RetargetSettings> read_settings(const std::string& path) {
  std::string text;
  try {
    text = read_file_limited(path, default_load_options().limits.max_file_bytes);
  } catch (const Error& e) {
    return e;
  }
  return parse_settings(path, text);
}

namespace {

// The shortest decimal text that reads back to `v` as a float, as a JSON number.
json float_json(float v) {
  char text[32];
  const auto end = std::to_chars(text, text + sizeof(text), v).ptr;
  return json::parse(std::string(text, end));
}

const char* ik_name(IkMode m) { return m == IkMode::kOn ? "on" : m == IkMode::kOff ? "off" : "auto"; }
const char* solver_name(Solver s) { return s == Solver::kCcd ? "ccd" : s == Solver::kJacobian ? "jacobian" : "fabrik"; }
const char* anchor_name(Anchor a) {
  switch (a) {
    case Anchor::kRelative: return "relative";
    case Anchor::kWorld: return "world";
    case Anchor::kFloor: return "floor";
    case Anchor::kContact: return "contact";
    case Anchor::kAuto: break;
  }
  return "auto";
}
const char* floor_name(FloorMode f) { return f == FloorMode::kWorld ? "world" : f == FloorMode::kClip ? "clip" : "auto"; }

json chain_json(const ChainSettings& c) {
  return {{"ik", ik_name(c.ik)},         {"solver", solver_name(c.solver)}, {"iterations", c.iterations},
          {"tolerance", float_json(c.tolerance)}, {"d", float_json(c.d)},  {"anchor", anchor_name(c.anchor)},
          {"plant", c.plant},            {"blend_frames", c.blend_frames},  {"toe_floor", c.toe_floor}};
}

}  // namespace

std::string settings_to_json(const RetargetSettings& s) {
  json doc;
  doc["defaults"] = chain_json(s.defaults);
  doc["chains"] = json::object();
  for (const auto& [name, chain] : s.chains) doc["chains"][name] = chain_json(chain);
  doc["root_motion"] = {{"floor", floor_name(s.root.floor)},
                        {"horizontal_scale", float_json(s.root.horizontal_scale)},
                        {"vertical_scale", float_json(s.root.vertical_scale)},
                        {"in_place", s.root.in_place},
                        {"foot_contact", s.root.foot_contact},
                        {"follow_plants", s.root.follow_plants},
                        {"level_hips", s.root.level_hips}};
  doc["rest_alignment"] = s.alignment == RestAlignment::kNone ? "none" : "align";
  doc["fps"] = float_json(s.fps);
  json contacts = {{"detect",
                    {{"height", float_json(s.contacts.height)},
                     {"release_height", float_json(s.contacts.release_height)},
                     {"speed", float_json(s.contacts.speed)},
                     {"release_speed", float_json(s.contacts.release_speed)},
                     {"min_duration", float_json(s.contacts.min_duration)}}}};
  if (!s.given_contacts.empty()) {
    contacts["clips"] = json::object();
    for (const auto& [clip, list] : s.given_contacts) {
      json items = json::array();
      for (const GivenContact& g : list) items.push_back({{"foot", g.foot}, {"first", g.first}, {"last", g.last}});
      contacts["clips"][clip] = items;
    }
  }
  doc["contacts"] = contacts;
  return doc.dump(2) + "\n";
}

Status write_settings_file(const std::string& path, const RetargetSettings& settings) {
  return write_file_atomically(path, settings_to_json(settings));
}

std::vector<std::string> settings_chains_unknown_to(const RetargetSettings& settings, const Rig& target) {
  std::vector<std::string> unknown;
  for (const auto& [name, chain] : settings.chains)
    if (target.armature.find_chain(name) < 0) unknown.push_back(name);
  return unknown;
}

}  // namespace chainshift::io
