#include "chainshift/contacts.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace chainshift {

std::vector<FootContact> detect_contacts(const Skeleton& skeleton, const DenseClip& clip, const std::vector<int>& feet,
                                         const glm::vec3& up_in, float height, const ContactSettings& cs) {
  std::vector<FootContact> out;
  const int frames = clip.frames, nj = clip.joints;
  if (frames < 2 || nj != skeleton.joint_count() || height <= 0.0f) return out;
  for (int f = 1; f < frames; ++f)
    if (!(clip.times[f] > clip.times[f - 1])) return out;
  const glm::vec3 up = glm::normalize(up_in);
  // World transforms of the feet and their ancestors only (a tenth of CMU's joints per foot).
  std::vector<std::uint8_t> needed(nj, 0);
  for (int joint : feet)
    for (int j = joint >= 0 && joint < nj ? joint : -1; j >= 0 && !needed[j]; j = skeleton.parents[j]) needed[j] = 1;
  std::vector<glm::mat4> world(static_cast<size_t>(frames) * nj);
  for (int f = 0; f < frames; ++f) {
    const Transform* local = clip.frame(f).data();
    glm::mat4* w = world.data() + static_cast<size_t>(f) * nj;
    for (int j = 0; j < nj; ++j)
      if (needed[j]) w[j] = (skeleton.parents[j] >= 0 ? w[skeleton.parents[j]] : clip.ancestor_world[f]) * local[j].matrix();
  }
  // Per foot: height above its own ground level (its 2nd percentile height over the clip, so a few
  // frames that dip through the floor do not set it), and horizontal velocity (central differences).
  const size_t nf = feet.size();
  std::vector<std::vector<float>> above(nf, std::vector<float>(frames));
  std::vector<std::vector<glm::vec3>> vel(nf, std::vector<glm::vec3>(frames));
  for (size_t i = 0; i < nf; ++i) {
    const int joint = feet[i];
    if (joint < 0 || joint >= nj) continue;
    auto at = [&](int f) { return glm::vec3(world[static_cast<size_t>(f) * nj + joint][3]); };
    std::vector<float> h(frames);
    for (int f = 0; f < frames; ++f) h[f] = glm::dot(at(f), up);
    std::vector<float> sorted = h;
    const size_t k = static_cast<size_t>(0.02 * static_cast<double>(frames - 1));
    std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(k), sorted.end());
    for (int f = 0; f < frames; ++f) {
      above[i][f] = (h[f] - sorted[k]) / height;
      const int a = std::max(0, f - 1), b = std::min(frames - 1, f + 1);
      glm::vec3 d = at(b) - at(a);
      d -= up * glm::dot(d, up);
      vel[i][f] = d / (clip.times[b] - clip.times[a]) / height;
    }
  }
  // The ground's own velocity at each frame: that of the slowest foot near the ground (the lowest
  // foot when none is). Zero for a walk over the floor; for an in-place clip (a game walk that
  // leaves the root at the origin) the stance foot slides back at walking speed, and speeds
  // relative to it are what a foot on a treadmill would show.
  std::vector<glm::vec3> ground_velocity(frames, glm::vec3(0.0f));
  for (int f = 0; f < frames; ++f) {
    float lowest = 3.4e38f, slowest = 3.4e38f;
    for (size_t i = 0; i < nf; ++i)
      if (above[i][f] < lowest) lowest = above[i][f], ground_velocity[f] = vel[i][f];
    for (size_t i = 0; i < nf; ++i)
      if (above[i][f] <= cs.height && glm::length(vel[i][f]) < slowest) slowest = glm::length(vel[i][f]), ground_velocity[f] = vel[i][f];
  }
  // Relative speeds only for an in-place clip: one whose ground moves at more than the contact speed
  // on most frames. A walk over the floor keeps absolute speeds, so feet that all move at once (a
  // jump, a pivot, CMU's first frame) are not taken for the ground moving.
  std::vector<float> ground_speed(frames);
  for (int f = 0; f < frames; ++f) ground_speed[f] = glm::length(ground_velocity[f]);
  std::nth_element(ground_speed.begin(), ground_speed.begin() + frames / 2, ground_speed.end());
  if (ground_speed[frames / 2] <= cs.speed) std::fill(ground_velocity.begin(), ground_velocity.end(), glm::vec3(0.0f));
  for (size_t i = 0; i < nf; ++i) {
    const int joint = feet[i];
    if (joint < 0 || joint >= nj) continue;
    bool in = false;
    int first = 0;
    auto at = [&](int f) { return glm::vec3(world[static_cast<size_t>(f) * nj + joint][3]); };
    auto close = [&](int last) {
      if (clip.times[last] - clip.times[first] + 1e-6f < cs.min_duration) return;
      glm::vec3 d = at(last) - at(first);
      d -= up * glm::dot(d, up);
      out.push_back({joint, skeleton.names[joint], first, last, glm::length(d) / height});
    };
    for (int f = 0; f < frames; ++f) {
      const float v = glm::length(vel[i][f] - ground_velocity[f]);
      if (!in && above[i][f] <= cs.height && v <= cs.speed) {
        in = true;
        first = f;
      } else if (in && (above[i][f] > cs.release_height || v > cs.release_speed)) {
        in = false;
        close(f - 1);
      }
    }
    if (in) close(frames - 1);
  }
  return out;
}

Result<std::vector<FootContact>> given_contacts(const Skeleton& skeleton, const DenseClip& clip,
                                                const std::vector<GivenContact>& given, const glm::vec3& up_in, float height) {
  const int nj = clip.joints;
  if (nj != skeleton.joint_count()) return Error("given contacts: the clip does not fit the skeleton", ErrorCode::kInvalidArgument);
  const glm::vec3 up = glm::normalize(up_in);
  auto world_at = [&](int joint, int f) {
    glm::mat4 w = clip.local[static_cast<size_t>(f) * nj + joint].matrix();
    for (int p = skeleton.parents[joint]; p >= 0; p = skeleton.parents[p]) w = clip.local[static_cast<size_t>(f) * nj + p].matrix() * w;
    return glm::vec3((clip.ancestor_world[f] * w)[3]);
  };
  std::vector<FootContact> out;
  for (const GivenContact& g : given) {
    const int joint = skeleton.find(g.foot);
    if (joint < 0 || skeleton.end_site[joint])
      return Error("given contact: the source has no joint '" + g.foot + "'", ErrorCode::kInvalidArgument);
    if (g.first < 0 || g.last < g.first || g.last >= clip.frames)
      return Error("given contact of '" + g.foot + "': frames " + std::to_string(g.first) + "-" + std::to_string(g.last) +
                       " are not within the clip's 0-" + std::to_string(clip.frames - 1),
                   ErrorCode::kInvalidArgument);
    glm::vec3 d = world_at(joint, g.last) - world_at(joint, g.first);
    d -= up * glm::dot(d, up);
    out.push_back({joint, skeleton.names[joint], g.first, g.last, height > 0.0f ? glm::length(d) / height : 0.0f});
  }
  std::sort(out.begin(), out.end(), [](const FootContact& a, const FootContact& b) {
    return a.joint != b.joint ? a.joint < b.joint : a.first < b.first;
  });
  return out;
}

}  // namespace chainshift
