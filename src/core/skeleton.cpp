#include "chainshift/skeleton.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_set>

#include <glm/gtc/matrix_transform.hpp>

#include "chainshift/error.h"

namespace chainshift {

glm::mat4 Transform::matrix() const {
  glm::mat4 m = glm::mat4_cast(glm::normalize(rotation));
  m[0] *= scale.x;
  m[1] *= scale.y;
  m[2] *= scale.z;
  m[3] = glm::vec4(translation, 1.0f);
  return m;
}

Transform Transform::from_matrix(const glm::mat4& m) {
  Transform t;
  t.translation = glm::vec3(m[3]);
  glm::vec3 c0(m[0]), c1(m[1]), c2(m[2]);
  t.scale = {glm::length(c0), glm::length(c1), glm::length(c2)};
  if (glm::dot(glm::cross(c0, c1), c2) < 0.0f) t.scale.x = -t.scale.x;
  glm::mat3 r(t.scale.x != 0.0f ? c0 / t.scale.x : glm::vec3(1, 0, 0),
              t.scale.y != 0.0f ? c1 / t.scale.y : glm::vec3(0, 1, 0),
              t.scale.z != 0.0f ? c2 / t.scale.z : glm::vec3(0, 0, 1));
  t.rotation = glm::normalize(glm::quat_cast(r));
  return t;
}

int Skeleton::find(std::string_view name) const {
  for (int j = 0; j < joint_count(); ++j)
    if (names[j] == name) return j;
  return -1;
}

std::vector<int> Skeleton::children(int joint) const {
  std::vector<int> out;
  for (int j = joint + 1; j < joint_count(); ++j)
    if (parents[j] == joint) out.push_back(j);
  return out;
}

namespace {
bool finite(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
bool finite(const glm::quat& q) { return std::isfinite(q.x) && std::isfinite(q.y) && std::isfinite(q.z) && std::isfinite(q.w); }
bool finite(const glm::mat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      if (!std::isfinite(m[c][r])) return false;
  return true;
}
bool finite(const Transform& t) { return finite(t.translation) && finite(t.rotation) && finite(t.scale); }
}  // namespace

void Skeleton::validate(const std::string& source) const {
  const size_t n = names.size();
  if (n == 0) throw Error(source + ": skeleton has no joints");
  if (parents.size() != n || rest_local.size() != n || node_local.size() != n || bind_world.size() != n ||
      offset.size() != n || deforms.size() != n || end_site.size() != n)
    throw Error(source + ": skeleton tables have inconsistent sizes");
  std::unordered_set<std::string> seen;
  for (size_t j = 0; j < n; ++j) {
    const std::string joint = source + ": joint '" + names[j] + "'";
    if (!seen.insert(names[j]).second) throw Error(joint + ": duplicate joint name");
    if (j == 0 ? parents[j] != -1 : (parents[j] < 0 || parents[j] >= static_cast<int>(j)))
      throw Error(joint + ": parent index " + std::to_string(parents[j]) + " breaks parent-before-child order");
    if (!finite(rest_local[j]) || !finite(node_local[j]) || !finite(bind_world[j]) || !finite(offset[j]))
      throw Error(joint + ": non-finite transform");
  }
  if (!finite(ancestor_world)) throw Error(source + ": non-finite transform above the skeleton root");
}

void local_to_world(const Skeleton& skeleton, std::span<const Transform> local, const glm::mat4& ancestor_world,
                    std::span<glm::mat4> global) {
  const int n = skeleton.joint_count();
  for (int j = 0; j < n; ++j) {
    const int p = skeleton.parents[j];
    global[j] = (p < 0 ? ancestor_world : global[p]) * local[j].matrix();
  }
}

std::vector<glm::vec3> rest_positions(const Skeleton& skeleton) {
  std::vector<glm::vec3> out(skeleton.joint_count());
  for (int j = 0; j < skeleton.joint_count(); ++j) out[j] = glm::vec3(skeleton.bind_world[j][3]);
  return out;
}

float rest_height(const Skeleton& skeleton) {
  float lo = std::numeric_limits<float>::max(), hi = std::numeric_limits<float>::lowest();
  for (int j = 0; j < skeleton.joint_count(); ++j) {
    if (skeleton.end_site[j]) continue;
    const float y = skeleton.bind_world[j][3].y;
    lo = std::min(lo, y);
    hi = std::max(hi, y);
  }
  return hi >= lo ? hi - lo : 0.0f;
}

}  // namespace chainshift
