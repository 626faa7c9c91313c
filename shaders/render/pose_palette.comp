#version 450
// Forward kinematics of one pose into the skinning palette: one invocation walks the joints in
// parent-before-child order (the Skeleton's order), so each reads its parent's world from the
// palette it has already written.
#extension GL_GOOGLE_include_directive : require
#include "render_layout.h"
layout(local_size_x = 1) in;

struct PoseJoint { vec4 translation; vec4 rotation; vec4 scale; };
struct TableJoint { mat4 offset; ivec4 parent; };
struct PaletteJoint { mat4 skin; mat4 world; };

layout(std430, set = 0, binding = 0) readonly buffer Poses { PoseJoint poses[]; };
layout(std430, set = 0, binding = 1) readonly buffer Table { TableJoint table[]; };
layout(std430, set = 0, binding = 2) writeonly buffer Palette { PaletteJoint palette[]; };

layout(push_constant) uniform Push {
  mat4 ancestor_world;
  uint pose_base;  // first joint of the pose in `poses`
  uint joint_count;
} pc;

mat4 trs(PoseJoint p) {
  vec4 q = p.rotation;
  float x = q.x, y = q.y, z = q.z, w = q.w;
  mat3 r = mat3(1.0 - 2.0 * (y * y + z * z), 2.0 * (x * y + w * z), 2.0 * (x * z - w * y),
                2.0 * (x * y - w * z), 1.0 - 2.0 * (x * x + z * z), 2.0 * (y * z + w * x),
                2.0 * (x * z + w * y), 2.0 * (y * z - w * x), 1.0 - 2.0 * (x * x + y * y));
  return mat4(vec4(r[0] * p.scale.x, 0.0), vec4(r[1] * p.scale.y, 0.0), vec4(r[2] * p.scale.z, 0.0),
              vec4(p.translation.xyz, 1.0));
}

// World transforms are kept in a local array too: the palette buffer is write-only here.
mat4 world[256];

void main() {
  for (uint j = 0; j < pc.joint_count && j < 256u; ++j) {
    int parent = table[j].parent.x;
    mat4 local = trs(poses[pc.pose_base + j]);
    world[j] = (parent < 0 ? pc.ancestor_world : world[parent]) * local;
    palette[j].skin = world[j] * table[j].offset;
    palette[j].world = world[j];
  }
}
