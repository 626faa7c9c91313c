#include "chainshift/canonical.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

namespace chainshift {

std::optional<glm::vec3> parse_axis(const std::string& text) {
  std::string t;
  for (char c : text) t.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  float sign = 1.0f;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1.0f : 1.0f;
    t.erase(0, 1);
  }
  if (t == "x") return glm::vec3(sign, 0, 0);
  if (t == "y") return glm::vec3(0, sign, 0);
  if (t == "z") return glm::vec3(0, 0, sign);
  return std::nullopt;
}

namespace {

glm::vec3 flatten(const glm::vec3& v, const glm::vec3& up) { return v - up * glm::dot(v, up); }

glm::vec3 snap(const glm::vec3& v) {
  const float cos_snap = std::cos(glm::radians(2.0f));
  for (int a = 0; a < 3; ++a) {
    glm::vec3 axis(0.0f);
    axis[a] = 1.0f;
    const float d = glm::dot(v, axis);
    if (std::abs(d) >= cos_snap) return axis * (d > 0 ? 1.0f : -1.0f);
  }
  return v;
}

}  // namespace

CanonicalFrame canonical_frame(const Skeleton& s, const Armature& arm, const CanonicalOptions& opt) {
  CanonicalFrame f;
  const int n = s.joint_count();
  const std::vector<glm::vec3> p = rest_positions(s);
  f.up = glm::normalize(opt.up.value_or(glm::vec3(0, 1, 0)));
  float lo = std::numeric_limits<float>::max(), hi = std::numeric_limits<float>::lowest();
  for (int j = 0; j < n; ++j) {
    if (s.end_site[j]) continue;
    lo = std::min(lo, glm::dot(p[j], f.up));
    hi = std::max(hi, glm::dot(p[j], f.up));
  }
  f.height = hi > lo ? hi - lo : 1.0f;
  f.metres_per_unit = opt.units.value_or(1.0f);

  // Chain tree: children of each chain, and each chain's sub-tree as a joint list in DFS order.
  const int nc = static_cast<int>(arm.chains.size());
  std::vector<std::vector<int>> kids(nc);
  for (int c = 1; c < nc; ++c)
    if (arm.chains[c].parent_chain >= 0) kids[arm.chains[c].parent_chain].push_back(c);
  std::function<void(int, std::vector<int>&, std::string&)> collect = [&](int c, std::vector<int>& joints, std::string& shape) {
    const auto nodes = arm.chains[c].nodes();
    joints.insert(joints.end(), nodes.begin(), nodes.end());
    shape += std::to_string(nodes.size()) + "(";
    for (int k : kids[c]) collect(k, joints, shape);
    shape += ")";
  };

  glm::vec3 lateral(0.0f);
  if (opt.forward) {
    f.forward = glm::normalize(flatten(*opt.forward, f.up));
  } else {
    // Mirror-image sibling sub-trees give the lateral axis (up to sign).
    std::vector<glm::vec3> votes;
    for (int c = 0; c < nc; ++c) {
      const auto& ks = kids[c];
      for (size_t a = 0; a < ks.size(); ++a)
        for (size_t b = a + 1; b < ks.size(); ++b) {
          std::vector<int> ja, jb;
          std::string sa, sb;
          collect(ks[a], ja, sa);
          collect(ks[b], jb, sb);
          if (sa != sb) continue;
          glm::vec3 v(0.0f);
          for (size_t k = 0; k < ja.size(); ++k) v += flatten(p[ja[k]] - p[jb[k]], f.up);
          v /= static_cast<float>(ja.size());
          votes.push_back(v);
        }
    }
    size_t strongest = 0;
    for (size_t k = 0; k < votes.size(); ++k)
      if (glm::length(votes[k]) > glm::length(votes[strongest])) strongest = k;
    for (const glm::vec3& v : votes) {
      const float sign = glm::dot(v, votes[strongest]) < 0.0f ? -1.0f : 1.0f;
      lateral += sign * v * glm::length(v);  // weighted by length: limbs outvote fingers
    }
    if (glm::length(lateral) < 1e-6f * f.height * f.height) {
      f.notes.push_back("no mirror-image limbs found: left taken from the file's +X");
      lateral = flatten(glm::vec3(1, 0, 0), f.up);
      if (glm::length(lateral) < 1e-6f) lateral = flatten(glm::vec3(0, 0, 1), f.up);
    }
    lateral = glm::normalize(lateral);
    glm::vec3 forward = glm::normalize(glm::cross(lateral, f.up));
    // Cues for the sign (see the header): feet point forward, knees bend forward, and a long
    // character's head lies ahead of its pelvis.
    float lowest = std::numeric_limits<float>::max();
    for (const Chain& c : arm.chains) lowest = std::min(lowest, glm::dot(p[c.end()], f.up));
    float cue = 0.0f;
    for (const Chain& c : arm.chains) {
      std::vector<int> nodes = c.nodes();
      size_t first = 0;
      if (c.parent_chain >= 0) nodes.insert(nodes.begin(), s.parents[c.joints[0]]), first = 1;
      if (nodes.size() < first + 2 || glm::dot(p[nodes.back()], f.up) > lowest + 0.05f * f.height) continue;
      auto h = [&](size_t k) { return glm::dot(p[nodes[k]], f.up); };
      float bottom = h(first);
      for (size_t k = first; k < nodes.size(); ++k) bottom = std::min(bottom, h(k));
      const float descent = h(first) - bottom;
      if (descent < 0.2f * f.height) continue;  // not a leg
      size_t ankle = first;
      while (ankle + 1 < nodes.size() && h(ankle) - bottom >= descent / 3.0f) ++ankle;
      // Knees: each joint above the ankle against the line between its neighbours, at its height.
      for (size_t k = first + 1; k < ankle; ++k) {
        const glm::vec3 a = p[nodes[k - 1]], b = p[nodes[k + 1]], m = p[nodes[k]];
        const float ha = glm::dot(a, f.up), hb = glm::dot(b, f.up), hm = glm::dot(m, f.up);
        if (!(ha > hm && hm > hb)) continue;
        cue += glm::dot(m - (a + (b - a) * ((ha - hm) / (ha - hb))), forward);
      }
      // Toes: the bones past the ankle.
      for (size_t k = ankle + 1; k < nodes.size(); ++k) cue += glm::dot(p[nodes[k]] - p[nodes[k - 1]], forward);
    }
    float extent_lo = std::numeric_limits<float>::max(), extent_hi = std::numeric_limits<float>::lowest();
    int top = -1;
    for (int j = 0; j < n; ++j) {
      if (s.end_site[j]) continue;
      extent_lo = std::min(extent_lo, glm::dot(p[j], forward));
      extent_hi = std::max(extent_hi, glm::dot(p[j], forward));
      if (top < 0 || glm::dot(p[j], f.up) > glm::dot(p[top], f.up)) top = j;
    }
    if (extent_hi - extent_lo > 0.8f * f.height) cue += glm::dot(p[top] - p[arm.pelvis], forward);
    if (std::abs(cue) >= 0.01f * f.height) {
      f.forward = cue > 0.0f ? forward : -forward;
      f.forward_from_cue = true;
    } else {
      glm::vec3 file_forward = flatten(glm::vec3(0, 0, 1), f.up);
      if (glm::length(file_forward) < 1e-3f) file_forward = flatten(glm::vec3(0, -1, 0), f.up);
      f.forward = glm::dot(forward, file_forward) >= 0.0f ? forward : -forward;
      f.notes.push_back("no clear facing cue: forward from the file convention");
    }
    f.forward = snap(f.forward);
  }
  f.left = glm::normalize(glm::cross(f.up, f.forward));
  f.forward = glm::normalize(glm::cross(f.left, f.up));
  f.rotation = glm::transpose(glm::mat3(f.left, f.up, f.forward));  // rows: left, up, forward
  const glm::vec3 pelvis = p[arm.pelvis];
  f.origin = pelvis - f.up * (glm::dot(pelvis, f.up) - lo);
  return f;
}

}  // namespace chainshift
