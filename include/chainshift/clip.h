// Clips: keyframed channels on joints (and on the scene nodes above the skeleton root), sampled at
// any time or into dense frames x joints arrays.
#pragma once

#include <span>
#include <string>
#include <vector>

#include "chainshift/skeleton.h"

namespace chainshift {

enum class Interpolation { kStep, kLinear, kCubicSpline };
enum class ChannelPath { kTranslation, kRotation, kScale };

struct Channel {
  // target >= 0: a joint index; target < 0: ancestor node (-target - 1), see Skeleton::ancestors.
  int target = 0;
  ChannelPath path = ChannelPath::kRotation;
  Interpolation interpolation = Interpolation::kLinear;
  std::vector<float> times;  // seconds, strictly increasing
  // 3 floats per key (translation, scale) or 4 (rotation quaternion x, y, z, w, glTF order).
  // Cubic spline keys hold in-tangent, value, out-tangent, as glTF stores them.
  std::vector<float> values;

  int components() const { return path == ChannelPath::kRotation ? 4 : 3; }
};

struct Clip {
  std::string name;
  float duration = 0.0f;           // seconds, as the format defines it (glTF: last key; BVH: frames x frame time)
  std::vector<float> frame_times;  // the clip's own frame times (BVH: k x frame time; glTF: union of key times)
  std::vector<Channel> channels;

  float start_time() const { return frame_times.empty() ? 0.0f : frame_times.front(); }
  float end_time() const { return frame_times.empty() ? 0.0f : frame_times.back(); }
  // Frames per second implied by the median key spacing (0 for a single frame).
  float nominal_fps() const;
};

// Samples one pose at time t (clamped to each channel's key range). Joints and components the clip
// does not key take the skeleton's node_local value. `local` has joint_count() entries; ancestor_world
// receives W_anc with animated ancestor nodes applied. No allocation.
void sample_clip(const Skeleton& skeleton, const Clip& clip, float time, std::span<Transform> local,
                 glm::mat4& ancestor_world);

// A clip sampled at given times: local[frame * joints + joint].
struct DenseClip {
  int frames = 0;
  int joints = 0;
  std::vector<float> times;
  std::vector<Transform> local;
  std::vector<glm::mat4> ancestor_world;  // one per frame

  std::span<const Transform> frame(int f) const {
    return {local.data() + static_cast<size_t>(f) * joints, static_cast<size_t>(joints)};
  }
};

DenseClip sample_dense(const Skeleton& skeleton, const Clip& clip, std::span<const float> times);
// At the clip's own frame times.
DenseClip sample_dense(const Skeleton& skeleton, const Clip& clip);
// At a fixed rate from start_time() to end_time() inclusive.
DenseClip sample_dense_at_rate(const Skeleton& skeleton, const Clip& clip, float fps);

// World transforms of every frame: world[frame * joints + joint].
std::vector<glm::mat4> world_transforms(const Skeleton& skeleton, const DenseClip& dense);

// Builds a clip with LINEAR channels keyed at `times` from dense local poses (translation and
// rotation on every joint; scale only where some frame is not unit). Used by the writers and bakers.
Clip clip_from_dense(const Skeleton& skeleton, const std::string& name, const DenseClip& dense);

}  // namespace chainshift
