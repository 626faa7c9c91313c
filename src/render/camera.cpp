// Cameras framed from a character's canonical frame.
#include <algorithm>
#include <cmath>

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

Camera frame_camera(const CanonicalFrame& frame, ViewAngle angle, const glm::vec3& floor, float extent, float aspect, float margin) {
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
  const float distance = half_extent / tan_half;
  c.eye = c.target + direction * distance;
  c.near_plane = 0.05f * distance;
  c.far_plane = 4.0f * distance;
  return c;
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
