// chainshift view's --script files: see script.h.
#include "script.h"

#include <fstream>
#include <map>
#include <sstream>

namespace chainshift::view {

namespace {

struct Arity {
  int min = 0, max = 0;
};

const std::map<std::string, Arity>& verbs() {
  static const std::map<std::string, Arity> v = {
      {"set", {2, 2}},      {"weights", {1, 1}},      {"rematch", {0, 0}},       {"pair", {2, 2}},  {"drop", {2, 2}}, {"drop-row", {2, 2}},  {"clip", {1, 1}},
      {"play", {0, 0}},     {"pause", {0, 0}},        {"frame", {1, 1}},         {"advance", {1, 1}}, {"sticks", {1, 1}},
      {"orbit", {2, 2}},    {"zoom", {1, 1}},         {"resize", {2, 2}},         {"screenshot", {1, 2}},    {"save-mapping", {1, 1}},
      {"save-settings", {1, 1}}, {"bake", {1, 1}}, {"bake-all", {1, 1}},    {"bench", {1, 1}},         {"quit", {0, 0}}};
  return v;
}

bool is_number(const std::string& text, bool integer) {
  try {
    size_t used = 0;
    if (integer) {
      if (std::stoi(text, &used) < 0) return false;
    } else {
      (void)std::stof(text, &used);
    }
    return used == text.size();
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace

Result<std::vector<ScriptAction>> parse_script(const std::string& name, const std::string& text) {
  std::vector<ScriptAction> actions;
  std::istringstream in(text);
  int number = 0;
  for (std::string line; std::getline(in, line);) {
    ++number;
    const size_t hash = line.find('#');
    if (hash != std::string::npos) line.resize(hash);
    std::istringstream words(line);
    ScriptAction a;
    a.line = number;
    if (!(words >> a.verb)) continue;
    auto fail = [&](const std::string& what) { return Error(name + ":" + std::to_string(number) + ": " + a.verb + ": " + what); };
    const auto it = verbs().find(a.verb);
    if (it == verbs().end()) return Error(name + ":" + std::to_string(number) + ": unknown action '" + a.verb + "'");
    if (a.verb == "set") {  // the value is the rest of the line (JSON may hold spaces)
      std::string pointer, value;
      words >> pointer;
      std::getline(words, value);
      value.erase(0, value.find_first_not_of(" \t"));
      value.erase(value.find_last_not_of(" \t\r") + 1);
      if (pointer.empty() || value.empty()) return fail("needs a JSON pointer and a value (set /defaults/d 0.5)");
      a.args = {pointer, value};
    } else {
      for (std::string w; words >> w;) a.args.push_back(w);
    }
    if (static_cast<int>(a.args.size()) < it->second.min || static_cast<int>(a.args.size()) > it->second.max)
      return fail("takes " + std::to_string(it->second.min) +
                  (it->second.max > it->second.min ? " or " + std::to_string(it->second.max) : "") + " argument(s)");
    if ((a.verb == "frame" || a.verb == "advance" || a.verb == "bench") && !is_number(a.args[0], true))
      return fail("'" + a.args[0] + "' is not a whole number");
    if ((a.verb == "orbit" || a.verb == "zoom") && (!is_number(a.args[0], false) || (a.args.size() > 1 && !is_number(a.args[1], false))))
      return fail("takes numbers");
    if (a.verb == "resize")
      for (const std::string& side : a.args)
        if (!is_number(side, true) || std::stoi(side) < 32 || std::stoi(side) > 2048)
          return fail("takes a width and a height, 32 to 2048 pixels each");
    if (a.verb == "sticks" && a.args[0] != "on" && a.args[0] != "off") return fail("takes on or off");
    if (a.verb == "screenshot" && a.args.size() == 2 && a.args[1] != "viewport") return fail("the second argument can only be 'viewport'");
    actions.push_back(std::move(a));
  }
  return actions;
}

Result<std::vector<ScriptAction>> read_script(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return Error(path + ": cannot read the script", ErrorCode::kIo);
  std::ostringstream text;
  text << in.rdbuf();
  return parse_script(path, text.str());
}

}  // namespace chainshift::view
