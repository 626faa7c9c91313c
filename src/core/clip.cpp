#include "chainshift/clip.h"

#include <algorithm>
#include <cassert>
#include <cmath>

namespace chainshift {

float Clip::nominal_fps() const {
  if (frame_times.size() < 2) return 0.0f;
  std::vector<float> gaps(frame_times.size() - 1);
  for (size_t i = 1; i < frame_times.size(); ++i) gaps[i - 1] = frame_times[i] - frame_times[i - 1];
  std::nth_element(gaps.begin(), gaps.begin() + gaps.size() / 2, gaps.end());
  const float gap = gaps[gaps.size() / 2];
  return gap > 0.0f ? 1.0f / gap : 0.0f;
}

namespace {

glm::quat quat_at(const float* v) { return glm::quat(v[3], v[0], v[1], v[2]); }  // stored x, y, z, w

// Finds the key interval: times[k] <= t < times[k+1]; u in [0, 1]. Clamped at both ends.
void locate(const std::vector<float>& times, float t, size_t& k, float& u) {
  const size_t n = times.size();
  if (t <= times.front() || n == 1) {
    k = 0;
    u = 0.0f;
    return;
  }
  if (t >= times.back()) {
    k = n - 1;
    u = 0.0f;
    return;
  }
  k = static_cast<size_t>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
  const float span = times[k + 1] - times[k];
  u = span > 0.0f ? (t - times[k]) / span : 0.0f;
}

// Samples `c` components at time t into out[0..c).
void sample_channel(const Channel& ch, float t, float* out) {
  const int c = ch.components();
  size_t k;
  float u;
  locate(ch.times, t, k, u);
  const size_t n = ch.times.size();
  if (ch.interpolation == Interpolation::kCubicSpline) {
    // Each key: in-tangent, value, out-tangent (glTF 2.0 appendix C).
    const float* key0 = ch.values.data() + k * 3 * c;
    if (u == 0.0f || k + 1 >= n) {
      std::copy(key0 + c, key0 + 2 * c, out);
    } else {
      const float* key1 = key0 + 3 * c;
      const float dt = ch.times[k + 1] - ch.times[k];
      const float u2 = u * u, u3 = u2 * u;
      const float h00 = 2 * u3 - 3 * u2 + 1, h10 = u3 - 2 * u2 + u, h01 = -2 * u3 + 3 * u2, h11 = u3 - u2;
      for (int i = 0; i < c; ++i)
        out[i] = h00 * key0[c + i] + h10 * dt * key0[2 * c + i] + h01 * key1[c + i] + h11 * dt * key1[i];
    }
    if (ch.path == ChannelPath::kRotation) {
      glm::quat q = glm::normalize(quat_at(out));
      out[0] = q.x, out[1] = q.y, out[2] = q.z, out[3] = q.w;
    }
    return;
  }
  const float* a = ch.values.data() + k * c;
  if (ch.interpolation == Interpolation::kStep || u == 0.0f || k + 1 >= n) {
    std::copy(a, a + c, out);
    return;
  }
  const float* b = a + c;
  if (ch.path == ChannelPath::kRotation) {
    const glm::quat q = glm::slerp(glm::normalize(quat_at(a)), glm::normalize(quat_at(b)), u);
    out[0] = q.x, out[1] = q.y, out[2] = q.z, out[3] = q.w;
  } else {
    for (int i = 0; i < c; ++i) out[i] = a[i] + (b[i] - a[i]) * u;
  }
}

void apply(const Channel& ch, float t, Transform& x) {
  float v[4];
  sample_channel(ch, t, v);
  switch (ch.path) {
    case ChannelPath::kTranslation: x.translation = {v[0], v[1], v[2]}; break;
    case ChannelPath::kScale: x.scale = {v[0], v[1], v[2]}; break;
    case ChannelPath::kRotation: x.rotation = glm::normalize(quat_at(v)); break;
  }
}

}  // namespace

void sample_clip(const Skeleton& skeleton, const Clip& clip, float time, std::span<Transform> local,
                 glm::mat4& ancestor_world) {
  const int n = skeleton.joint_count();
  assert(static_cast<int>(local.size()) >= n);
  std::copy(skeleton.node_local.begin(), skeleton.node_local.end(), local.begin());
  bool ancestors_animated = false;
  for (const Channel& ch : clip.channels) {
    if (ch.times.empty()) continue;
    if (ch.target >= 0) {
      if (ch.target < n) apply(ch, time, local[ch.target]);
    } else {
      ancestors_animated = true;
    }
  }
  if (!ancestors_animated) {
    ancestor_world = skeleton.ancestor_world;
    return;
  }
  // Rare path (KayKit animates its armature node): ancestors are few, a small fixed buffer suffices.
  constexpr size_t kMaxAncestors = 32;
  Transform anc[kMaxAncestors];
  const size_t na = std::min(skeleton.ancestors.size(), kMaxAncestors);
  for (size_t a = 0; a < na; ++a) anc[a] = skeleton.ancestors[a].rest;
  for (const Channel& ch : clip.channels) {
    if (ch.target >= 0 || ch.times.empty()) continue;
    const size_t a = static_cast<size_t>(-ch.target - 1);
    if (a < na) apply(ch, time, anc[a]);
  }
  ancestor_world = glm::mat4(1.0f);
  for (size_t a = 0; a < na; ++a) ancestor_world = ancestor_world * anc[a].matrix();
}

DenseClip sample_dense(const Skeleton& skeleton, const Clip& clip, std::span<const float> times) {
  DenseClip d;
  d.frames = static_cast<int>(times.size());
  d.joints = skeleton.joint_count();
  d.times.assign(times.begin(), times.end());
  d.local.resize(static_cast<size_t>(d.frames) * d.joints);
  d.ancestor_world.resize(d.frames);
  for (int f = 0; f < d.frames; ++f)
    sample_clip(skeleton, clip, times[f], {d.local.data() + static_cast<size_t>(f) * d.joints, static_cast<size_t>(d.joints)},
                d.ancestor_world[f]);
  return d;
}

DenseClip sample_dense(const Skeleton& skeleton, const Clip& clip) {
  return sample_dense(skeleton, clip, clip.frame_times);
}

DenseClip sample_dense_at_rate(const Skeleton& skeleton, const Clip& clip, float fps) {
  std::vector<float> times;
  const double t0 = clip.start_time(), t1 = clip.end_time();
  const double step = fps > 0.0f ? 1.0 / fps : 0.0;
  if (step <= 0.0) {
    times.push_back(static_cast<float>(t0));
  } else {
    const long count = static_cast<long>(std::floor((t1 - t0) / step + 1e-6)) + 1;
    for (long k = 0; k < count; ++k) times.push_back(static_cast<float>(t0 + k * step));
  }
  return sample_dense(skeleton, clip, times);
}

std::vector<glm::mat4> world_transforms(const Skeleton& skeleton, const DenseClip& dense) {
  std::vector<glm::mat4> out(static_cast<size_t>(dense.frames) * dense.joints);
  for (int f = 0; f < dense.frames; ++f)
    local_to_world(skeleton, dense.frame(f), dense.ancestor_world[f],
                   {out.data() + static_cast<size_t>(f) * dense.joints, static_cast<size_t>(dense.joints)});
  return out;
}

Clip clip_from_dense(const Skeleton& skeleton, const std::string& name, const DenseClip& dense) {
  Clip clip;
  clip.name = name;
  clip.frame_times = dense.times;
  clip.duration = dense.times.empty() ? 0.0f : dense.times.back();
  for (int j = 0; j < dense.joints && j < skeleton.joint_count(); ++j) {
    Channel t{j, ChannelPath::kTranslation, Interpolation::kLinear, dense.times, {}};
    Channel r{j, ChannelPath::kRotation, Interpolation::kLinear, dense.times, {}};
    Channel s{j, ChannelPath::kScale, Interpolation::kLinear, dense.times, {}};
    bool unit_scale = true;
    glm::quat previous(1, 0, 0, 0);
    for (int f = 0; f < dense.frames; ++f) {
      const Transform& x = dense.local[static_cast<size_t>(f) * dense.joints + j];
      t.values.insert(t.values.end(), {x.translation.x, x.translation.y, x.translation.z});
      glm::quat q = glm::normalize(x.rotation);
      if (f > 0 && glm::dot(q, previous) < 0.0f) q = -q;  // keep neighbours in one hemisphere
      previous = q;
      r.values.insert(r.values.end(), {q.x, q.y, q.z, q.w});
      s.values.insert(s.values.end(), {x.scale.x, x.scale.y, x.scale.z});
      if (glm::any(glm::greaterThan(glm::abs(x.scale - glm::vec3(1.0f)), glm::vec3(1e-6f)))) unit_scale = false;
    }
    clip.channels.push_back(std::move(t));
    clip.channels.push_back(std::move(r));
    if (!unit_scale) clip.channels.push_back(std::move(s));
  }
  return clip;
}

}  // namespace chainshift
