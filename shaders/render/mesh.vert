#version 450
// Linear blend skinning from the palette (render_layout.h).
layout(location = 0) in vec3 in_position;  // bind-pose world space
layout(location = 1) in vec3 in_normal;
layout(location = 2) in vec2 in_uv;
layout(location = 3) in uvec4 in_joints;
layout(location = 4) in vec4 in_weights;

struct PaletteJoint { mat4 skin; mat4 world; };
layout(std430, set = 0, binding = 0) readonly buffer Palette { PaletteJoint palette[]; };

layout(push_constant) uniform Push {
  mat4 view_proj;
  vec4 base_color;
  vec4 light_dir;  // world, towards the light
} pc;

layout(location = 0) out vec3 out_normal;
layout(location = 1) out vec2 out_uv;

void main() {
  mat4 skin = in_weights.x * palette[in_joints.x].skin + in_weights.y * palette[in_joints.y].skin +
              in_weights.z * palette[in_joints.z].skin + in_weights.w * palette[in_joints.w].skin;
  vec4 world = skin * vec4(in_position, 1.0);
  out_normal = mat3(skin) * in_normal;
  out_uv = in_uv;
  gl_Position = pc.view_proj * world;
}
