// Cameras framed from a character's canonical frame.
#include <algorithm>
#include <cmath>
#include <limits>

#include <glm/gtc/matrix_transform.hpp>

#include "chainshift/render.h"

namespace chainshift::render {

const char* view_angle_name(ViewAngle angle) {
  switch (angle) {
    case ViewAngle::kFront: return "front";
    case ViewAngle::kSide: return "side";
    case ViewAngle::kThreeQuarter: return "three-quarter";
  }
  return "?";
}

glm::mat4 Camera::view_projection(float aspect) const {
  glm::mat4 projection = glm::perspectiveRH_ZO(fov_y, aspect, near_plane, far_plane);
  projection[1][1] *= -1.0f;  // Vulkan's clip space has y down
  return projection * glm::lookAtRH(eye, target, up);
}

Camera frame_camera(const CanonicalFrame& frame, ViewAngle angle, const glm::vec3& floor, float extent, float aspect, float margin,
                    const glm::vec2& footprint) {
  const glm::vec3 up = glm::normalize(frame.up);
  glm::vec3 direction = frame.forward;  // from the character towards the camera
  if (angle == ViewAngle::kSide) direction = frame.left;
  if (angle == ViewAngle::kThreeQuarter) direction = glm::normalize(frame.forward + frame.left);
  direction = glm::normalize(direction + 0.15f * up);  // a little from above
  const float tall = extent > 0.0f ? extent : frame.height;
  Camera c;
  c.up = up;
  c.target = floor + up * (0.5f * tall);
  c.fov_y = 0.6f;
  // The distance at which tall * (1 + 2 margin) fills the smaller of the two fields of view.
  const float half_extent = 0.5f * tall * (1.0f + 2.0f * margin);
  const float tan_half = std::tan(0.5f * c.fov_y) * std::min(1.0f, aspect);
  float distance = half_extent / tan_half;
  // Across the image: the footprint seen from `direction` (its extent along the image's horizontal),
  // in the horizontal field of view; the nearer of the two distances would cut a long body off.
  const glm::vec3 across = glm::cross(up, direction);
  if (glm::length(across) > 1e-6f && (footprint.x > 0.0f || footprint.y > 0.0f)) {
    const glm::vec3 h = glm::normalize(across);
    const float span = std::abs(glm::dot(h, glm::normalize(frame.forward))) * footprint.x +
                       std::abs(glm::dot(h, glm::normalize(frame.left))) * footprint.y;
    // Twice the margin: a body stretches along its length as it moves (a gallop, a lunge).
    const float half_span = 0.5f * span * (1.0f + 4.0f * margin);
    distance = std::max(distance, half_span / (std::tan(0.5f * c.fov_y) * aspect));
  }
  c.eye = c.target + direction * distance;
  c.near_plane = 0.05f * distance;
  c.far_plane = 4.0f * distance;
  return c;
}

Footprint footprint(const Skeleton& skeleton, const io::CharacterMeshes& meshes, const CanonicalFrame& frame, int pelvis) {
  const glm::vec3 forward = glm::normalize(frame.forward), left = glm::normalize(frame.left);
  glm::vec2 low(std::numeric_limits<float>::max()), high(-std::numeric_limits<float>::max());
  auto add = [&](const glm::vec3& p) {
    const glm::vec2 q(glm::dot(p, forward), glm::dot(p, left));
    low = glm::min(low, q);
    high = glm::max(high, q);
  };
  // What is drawn: the meshes, or without them the joints that deform (a pole target hangs far in
  // front of a Quaternius animal).
  for (const io::MeshPrimitive& p : meshes.primitives)
    for (const glm::vec3& v : p.positions) add(v);
  if (low.x > high.x) {
    bool any_deforms = false;
    for (int j = 0; j < skeleton.joint_count(); ++j) any_deforms |= skeleton.deforms[static_cast<size_t>(j)] != 0;
    for (int j = 0; j < skeleton.joint_count(); ++j)
      if (!skeleton.end_site[static_cast<size_t>(j)] && (!any_deforms || skeleton.deforms[static_cast<size_t>(j)]))
        add(glm::vec3(skeleton.bind_world[static_cast<size_t>(j)][3]));
  }
  Footprint f;
  if (low.x > high.x) return f;
  f.size = high - low;
  if (pelvis >= 0 && pelvis < skeleton.joint_count()) {
    const glm::vec3 p(skeleton.bind_world[static_cast<size_t>(pelvis)][3]);
    f.center = 0.5f * (low + high) - glm::vec2(glm::dot(p, forward), glm::dot(p, left));
  }
  return f;
}

float mesh_extent(const io::CharacterMeshes& meshes, const CanonicalFrame& frame) {
  float low = 0.0f, high = 0.0f;
  bool any = false;
  for (const io::MeshPrimitive& p : meshes.primitives)
    for (const glm::vec3& v : p.positions) {
      const float h = glm::dot(v - frame.origin, frame.up);
      low = any ? std::min(low, h) : h;
      high = any ? std::max(high, h) : h;
      any = true;
    }
  return any ? high - low : 0.0f;
}

glm::vec3 ground_below(std::span<const glm::mat4> world, int joint, const glm::vec3& up_in) {
  const glm::vec3 up = glm::normalize(up_in);
  float lowest = glm::dot(glm::vec3(world[joint][3]), up);
  for (const glm::mat4& m : world) lowest = std::min(lowest, glm::dot(glm::vec3(m[3]), up));
  const glm::vec3 p(world[joint][3]);
  return p - up * (glm::dot(p, up) - lowest);
}

}  // namespace chainshift::render
