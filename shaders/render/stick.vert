#version 450
// Bone sticks: each bone is a screen-space quad (six vertices) from the parent joint to the child,
// tapering from width_px at the parent to a third of it at the child.
layout(location = 0) in uvec2 in_bone;   // parent joint, child joint
layout(location = 1) in vec2 in_corner;  // (along 0|1, side -1|1)

struct PaletteJoint { mat4 skin; mat4 world; };
layout(std430, set = 0, binding = 0) readonly buffer Palette { PaletteJoint palette[]; };

layout(push_constant) uniform Push {
  mat4 view_proj;
  vec4 color;
  vec4 viewport_width_px;  // (width, height, stick width, 0)
} pc;

void main() {
  vec4 a = pc.view_proj * vec4(palette[in_bone.x].world[3].xyz, 1.0);
  vec4 b = pc.view_proj * vec4(palette[in_bone.y].world[3].xyz, 1.0);
  vec2 size = pc.viewport_width_px.xy;
  vec2 d = (b.xy / b.w - a.xy / a.w) * size;
  d = length(d) > 1e-6 ? normalize(d) : vec2(1.0, 0.0);
  vec2 side = vec2(-d.y, d.x);
  vec4 p = mix(a, b, in_corner.x);
  float half_width = 0.5 * pc.viewport_width_px.z * mix(1.0, 0.35, in_corner.x);
  p.xy += side * in_corner.y * half_width * 2.0 / size * p.w;
  gl_Position = p;
}
