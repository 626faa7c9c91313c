// Internals of the BVH reader and writer, exposed for the tests only.
#pragma once

#include <array>
#include <optional>
#include <string_view>

#include <glm/glm.hpp>
#include <glm/gtc/quaternion.hpp>

namespace chainshift::io::bvh_detail {

// Axis indices (0 = X, 1 = Y, 2 = Z) in the order BVH lists rotation channels: R = R(a0) * R(a1) * R(a2).
using AxisOrder = std::array<int, 3>;

// "ZYX" -> {2, 1, 0}; case-insensitive. Empty when the text is not a permutation of X, Y, Z.
std::optional<AxisOrder> parse_axis_order(std::string_view text);

// The quaternion of R(a0)(angles[0]) * R(a1)(angles[1]) * R(a2)(angles[2]), angles in radians.
glm::dquat quat_from_euler(const glm::dvec3& angles, const AxisOrder& order);

// Angles (radians) with quat_from_euler(angles, order) == ±q. The middle angle lies in [-pi/2, pi/2];
// at gimbal lock the last angle is 0 and the first takes the whole remaining rotation, so the
// round trip stays exact to rounding everywhere.
glm::dvec3 euler_from_quat(const glm::dquat& q, const AxisOrder& order);

}  // namespace chainshift::io::bvh_detail
