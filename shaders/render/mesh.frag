#version 450
layout(location = 0) in vec3 in_normal;
layout(location = 1) in vec2 in_uv;
layout(set = 0, binding = 1) uniform sampler2D base_texture;
layout(push_constant) uniform Push {
  mat4 view_proj;
  vec4 base_color;
  vec4 light_dir;
} pc;
layout(location = 0) out vec4 out_color;

void main() {
  vec3 n = normalize(in_normal);
  if (!gl_FrontFacing) n = -n;
  vec4 albedo = pc.base_color * texture(base_texture, in_uv);
  // A key light and a sky/ground hemisphere: enough to read the shape of the body.
  float key = max(dot(n, pc.light_dir.xyz), 0.0);
  float sky = 0.5 + 0.5 * n.y;
  vec3 light = vec3(0.22) + 0.18 * sky + 0.7 * key;
  out_color = vec4(albedo.rgb * light, 1.0);
}
