#include "common.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fstream>
#include <sstream>

#include <nlohmann/json.hpp>

#include "chainshift/canonical.h"
#include "chainshift/matching.h"

namespace chainshift::cli {

namespace fs = std::filesystem;

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

namespace {

std::string quoted_list(const std::vector<std::string>& items) {
  std::string out;
  for (const std::string& i : items) out += (out.empty() ? "" : ", ") + ("'" + i + "'");
  return out;
}

// "my%20skin.png" -> "my skin.png" (as the glTF reader and writer decode relative URIs).
std::string decode_uri(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(static_cast<unsigned char>(uri[i + 1])) &&
        std::isxdigit(static_cast<unsigned char>(uri[i + 2]))) {
      out += static_cast<char>(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

// The relative buffer and image URIs of a .gltf file (decoded), in its "buffers" and "images".
struct GltfReferences {
  std::vector<std::string> buffers, images;
};

GltfReferences gltf_references(const std::string& file) {
  GltfReferences refs;
  if (lower(fs::path(file).extension().string()) != ".gltf") return refs;
  std::ifstream in(file, std::ios::binary);
  const nlohmann::json doc = nlohmann::json::parse(in, nullptr, /*allow_exceptions=*/false);
  if (!doc.is_object()) return refs;  // the reader reports a broken file itself
  auto collect = [&](const char* key, std::vector<std::string>& out) {
    if (!doc.contains(key) || !doc[key].is_array()) return;
    for (const auto& item : doc[key]) {
      const std::string uri = item.is_object() && item.contains("uri") && item["uri"].is_string() ? item["uri"].get<std::string>() : "";
      out.push_back(uri.rfind("data:", 0) == 0 ? "" : decode_uri(uri));
    }
  };
  collect("buffers", refs.buffers);
  collect("images", refs.images);
  return refs;
}

}  // namespace

CLI::Validator number_at_least(double min, bool integer) {
  const std::string kind = integer ? "a whole number" : "a number";
  std::ostringstream bound;
  bound << min;
  return CLI::Validator(
      [=, b = bound.str()](std::string& text) -> std::string {
        double value = 0.0;
        const char* end = text.data() + text.size();
        bool ok = false;
        if (integer) {
          long long v = 0;
          const auto [p, ec] = std::from_chars(text.data(), end, v);
          ok = ec == std::errc() && p == end;
          value = static_cast<double>(v);
        } else {
          const auto [p, ec] = std::from_chars(text.data(), end, value);
          ok = ec == std::errc() && p == end && std::isfinite(value);
        }
        if (!ok) return "'" + text + "' is not " + kind;
        if (value < min) return "'" + text + "' is below " + b;
        return "";
      },
      integer ? "INT>=" + bound.str() : "NUMBER>=" + bound.str());
}

CLI::Validator one_of(const std::vector<std::string>& choices) {
  std::string names;
  for (const std::string& c : choices) names += (names.empty() ? "" : "|") + c;
  return CLI::Validator(
      [choices](std::string& text) -> std::string {
        if (std::find(choices.begin(), choices.end(), text) != choices.end()) return "";
        std::string list;
        for (const std::string& c : choices) list += (list.empty() ? "" : ", ") + c;
        return "'" + text + "' is not one of " + list;
      },
      names);
}

CLI::Validator axis_value() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        return parse_axis(text) ? "" : "'" + text + "' is not an axis (use +X, -Y, +Z, ...)";
      },
      "AXIS");
}

CLI::Validator weights_value() {
  return CLI::Validator(
      [](std::string& text) -> std::string {
        const Result<MatchWeights> w = parse_weights(text);
        if (w) return "";
        std::string m = w.error().what();
        const std::string prefix = "--weights: ";
        return m.rfind(prefix, 0) == 0 ? m.substr(prefix.size()) : m;
      },
      "KEY=VALUE,...");
}

PixelSize parse_size(const std::string& text, const std::string& example) {
  const size_t x = text.find_first_of("xX");
  PixelSize s;
  try {
    if (x == std::string::npos) throw std::invalid_argument("no x");
    size_t used = 0;
    s.width = std::stoi(text.substr(0, x), &used);
    if (used != x) throw std::invalid_argument("width");
    s.height = std::stoi(text.substr(x + 1), &used);
    if (used != text.size() - x - 1) throw std::invalid_argument("height");
  } catch (const std::exception&) {
    throw UsageError("--size: '" + text + "' is not WIDTHxHEIGHT (e.g. " + example + ")");
  }
  if (s.width < 32 || s.height < 32 || s.width > 2048 || s.height > 2048)
    throw UsageError("--size: '" + text + "': each side must be 32 to 2048 pixels");
  return s;
}

int find_clip_or_fail(const Character& character, const std::string& file, const std::string& name) {
  const int c = character.find_clip(name);
  if (c >= 0) return c;
  std::vector<std::string> names;
  for (const Clip& k : character.clips) names.push_back(k.name);
  throw Error(file + ": no clip named '" + name + "' (" +
              (names.empty() ? std::string("it has no clips") : "it has " + quoted_list(names)) + ")");
}

std::string file_safe(const std::string& name) {
  std::string out;
  for (unsigned char c : name) out += (std::isalnum(c) || c == '-' || c == '.' || c == '_') ? static_cast<char>(c) : '_';
  if (out.empty() || out == "." || out == "..") out = "clip";
  return out;
}

std::string unique_clip_name(const std::string& wanted, std::set<std::string>& used) {
  std::string name = wanted;
  for (int k = 1; used.count(name); ++k) name = wanted + "." + std::to_string(k);
  used.insert(name);
  return name;
}

void RunInputs::add(const std::string& path, const std::string& what) {
  if (path.empty()) return;
  inputs_.push_back({path, what});
  const GltfReferences refs = gltf_references(path);
  const fs::path folder = fs::path(path).parent_path();
  for (const std::string& b : refs.buffers)
    if (!b.empty()) inputs_.push_back({folder / b, "a buffer of " + what + " " + path});
  for (const std::string& i : refs.images)
    if (!i.empty()) inputs_.push_back({folder / i, "an image of " + what + " " + path});
}

void RunInputs::check_output(const std::string& output, const std::string& what) const {
  std::error_code ec;
  if (!fs::exists(output, ec)) return;
  for (const Input& in : inputs_) {
    if (!fs::equivalent(output, in.path, ec)) continue;
    throw Error(what + " " + output + " would overwrite " + in.what + " (" + in.path.string() +
                "), an input of this run: write it somewhere else");
  }
}

std::vector<std::string> gltf_output_files(const std::string& out, const std::string& target_file) {
  std::vector<std::string> files = {out};
  const fs::path path(out);
  if (lower(path.extension().string()) != ".gltf") return files;
  const fs::path folder = path.parent_path();
  const GltfReferences refs = gltf_references(target_file);
  const size_t buffers = std::max<size_t>(1, refs.buffers.size());
  for (size_t b = 0; b < buffers; ++b)
    files.push_back((folder / (path.stem().string() + (b == 0 ? "" : "_" + std::to_string(b)) + ".bin")).string());
  // Images keep their file name (or "image" when it has a folder part), numbered when names repeat.
  for (const std::string& uri : refs.images) {
    if (uri.empty()) continue;
    const fs::path name = uri.find_first_of("/\\") == std::string::npos ? fs::path(uri) : fs::path("image");
    files.push_back((folder / name).string());
    for (size_t k = 1; k <= refs.images.size(); ++k)
      files.push_back((folder / (name.stem().string() + "_" + std::to_string(k) + name.extension().string())).string());
  }
  return files;
}

}  // namespace chainshift::cli
