#include "chainshift/metrics.h"

#include <algorithm>
#include <cmath>

#include "chainshift/error.h"

namespace chainshift {

namespace {

float percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.0f;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * static_cast<double>(v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

std::pair<int, int> resolve(const Skeleton& s, const SegmentLabel& l) {
  const int a = s.find(l.from), b = s.find(l.to);
  if (a < 0 || b < 0) throw Error("segment '" + l.name + "': unknown joint '" + (a < 0 ? l.from : l.to) + "'");
  return {a, b};
}

DirectionReport direction_errors(const Rig& source, const std::vector<glm::mat4>& sw,
                                      const std::vector<SegmentLabel>& source_labels, const Rig& target,
                                      const std::vector<glm::mat4>& tw,
                                      const std::vector<SegmentLabel>& target_labels, int frames) {
  DirectionReport report;
  std::vector<float> all;
  const size_t ns = static_cast<size_t>(source.skeleton->joint_count());
  const size_t nt = static_cast<size_t>(target.skeleton->joint_count());
  for (const SegmentLabel& tl : target_labels) {
    auto it = std::find_if(source_labels.begin(), source_labels.end(), [&](const SegmentLabel& s) { return s.name == tl.name; });
    if (it == source_labels.end()) continue;
    const auto [sa, sb] = resolve(*source.skeleton, *it);
    const auto [ta, tb] = resolve(*target.skeleton, tl);
    std::vector<float> angles;
    for (int f = 0; f < frames; ++f) {
      const glm::vec3 ds = source.frame.direction(glm::vec3(sw[f * ns + sb][3]) - glm::vec3(sw[f * ns + sa][3]));
      const glm::vec3 dt = target.frame.direction(glm::vec3(tw[f * nt + tb][3]) - glm::vec3(tw[f * nt + ta][3]));
      if (glm::length(ds) <= 0.0f || glm::length(dt) <= 0.0f) continue;
      const float c = std::clamp(glm::dot(glm::normalize(ds), glm::normalize(dt)), -1.0f, 1.0f);
      angles.push_back(glm::degrees(std::acos(c)));
    }
    SegmentError e;
    e.name = tl.name;
    for (float a : angles) e.mean_deg += a, e.max_deg = std::max(e.max_deg, a);
    if (!angles.empty()) e.mean_deg /= static_cast<float>(angles.size());
    e.p95_deg = percentile(angles, 0.95);
    all.insert(all.end(), angles.begin(), angles.end());
    report.segments.push_back(e);
  }
  for (float a : all) report.mean_deg += a;
  if (!all.empty()) report.mean_deg /= static_cast<float>(all.size());
  report.p95_deg = percentile(all, 0.95);
  return report;
}

}  // namespace

Result<DirectionReport> limb_direction_errors(const Rig& source, const std::vector<glm::mat4>& sw,
                                              const std::vector<SegmentLabel>& source_labels, const Rig& target,
                                              const std::vector<glm::mat4>& tw, const std::vector<SegmentLabel>& target_labels,
                                              int frames) {
  const size_t need_s = static_cast<size_t>(std::max(frames, 0)) * static_cast<size_t>(source.skeleton->joint_count());
  const size_t need_t = static_cast<size_t>(std::max(frames, 0)) * static_cast<size_t>(target.skeleton->joint_count());
  if (sw.size() < need_s || tw.size() < need_t)
    return Error("limb_direction_errors: world transforms for fewer than " + std::to_string(frames) + " frames",
                 ErrorCode::kInvalidArgument);
  try {
    return direction_errors(source, sw, source_labels, target, tw, target_labels, frames);
  } catch (const Error& e) {
    return e;
  }
}

}  // namespace chainshift
