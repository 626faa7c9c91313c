// LoadLimits as text: "joints=200000,file_bytes=4G" (the command line's --limits).
#include <charconv>
#include <cmath>
#include <limits>
#include <sstream>

#include "chainshift/io.h"

namespace chainshift::io {

namespace {

// One key: its name (the LoadLimits field without "max_") and where its value goes.
struct LimitKey {
  const char* name;
  uint64_t LoadLimits::*bytes = nullptr;  // a byte count: K, M and G suffixes allowed
  size_t LoadLimits::*count = nullptr;
  double LoadLimits::*seconds = nullptr;
};

const LimitKey kKeys[] = {
    {"file_bytes", &LoadLimits::max_file_bytes},       {"buffer_bytes", &LoadLimits::max_buffer_bytes},
    {"data_uri_bytes", &LoadLimits::max_data_uri_bytes}, {"joints", nullptr, &LoadLimits::max_joints},
    {"depth", nullptr, &LoadLimits::max_depth},         {"frames", nullptr, &LoadLimits::max_frames},
    {"channels", nullptr, &LoadLimits::max_channels},   {"duration_s", nullptr, nullptr, &LoadLimits::max_duration_s},
    {"total_keys", nullptr, &LoadLimits::max_total_keys},
};

std::string key_list() {
  std::string list;
  for (const LimitKey& k : kKeys) list += (list.empty() ? "" : ", ") + std::string(k.name);
  return list;
}

// "4G" -> 4 << 30; "1000" -> 1000 (suffixes only when `suffixes`). False on anything else, zero and
// overflow included.
bool parse_count(const std::string& text, bool suffixes, uint64_t* out) {
  uint64_t value = 0;
  const char* begin = text.data();
  const char* end = begin + text.size();
  const auto [p, ec] = std::from_chars(begin, end, value);
  if (ec != std::errc() || p == begin) return false;
  int shift = 0;
  if (p != end) {
    if (!suffixes || p + 1 != end) return false;
    switch (*p) {
      case 'K': case 'k': shift = 10; break;
      case 'M': case 'm': shift = 20; break;
      case 'G': case 'g': shift = 30; break;
      default: return false;
    }
  }
  if (value == 0 || value > (std::numeric_limits<uint64_t>::max() >> shift)) return false;
  *out = value << shift;
  return true;
}

std::string with_suffix(uint64_t bytes) {
  static const std::pair<int, const char*> kSuffixes[] = {{30, "G"}, {20, "M"}, {10, "K"}};
  for (const auto& [shift, suffix] : kSuffixes)
    if (bytes >= (uint64_t{1} << shift) && bytes % (uint64_t{1} << shift) == 0) return std::to_string(bytes >> shift) + suffix;
  return std::to_string(bytes);
}

}  // namespace

Result<LoadLimits> parse_load_limits(const std::string& text, LoadLimits limits) {
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const size_t eq = item.find('=');
    if (eq == std::string::npos) return Error("--limits: '" + item + "' is not key=value");
    const std::string name = item.substr(0, eq), value = item.substr(eq + 1);
    const LimitKey* key = nullptr;
    for (const LimitKey& k : kKeys)
      if (name == k.name) key = &k;
    if (!key) return Error("--limits: unknown limit '" + name + "' (" + key_list() + ")");
    if (key->seconds) {
      double seconds = 0.0;
      const auto [p, ec] = std::from_chars(value.data(), value.data() + value.size(), seconds);
      if (ec != std::errc() || p != value.data() + value.size() || !std::isfinite(seconds) || seconds <= 0.0)
        return Error("--limits: " + name + ": '" + value + "' is not a number of seconds above 0");
      limits.*key->seconds = seconds;
      continue;
    }
    uint64_t n = 0;
    if (!parse_count(value, key->bytes != nullptr, &n) || (key->count && n > std::numeric_limits<size_t>::max()))
      return Error("--limits: " + name + ": '" + value + "' is not a whole number above 0" +
                   (key->bytes ? " (K, M or G may follow)" : ""));
    if (key->bytes)
      limits.*key->bytes = n;
    else
      limits.*key->count = static_cast<size_t>(n);
  }
  return limits;
}

std::string format_load_limits(const LoadLimits& limits) {
  std::ostringstream out;
  for (const LimitKey& k : kKeys) {
    out << (&k == kKeys ? "" : ",") << k.name << '=';
    if (k.bytes)
      out << with_suffix(limits.*k.bytes);
    else if (k.count)
      out << limits.*k.count;
    else
      out << limits.*k.seconds;
  }
  return out.str();
}

}  // namespace chainshift::io
