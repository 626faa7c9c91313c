// The preview renderer's buffer layouts, shared by src/render (C++) and shaders/render/*.
// Pose input (the retargeter's HostOutput layout): per pose, per joint, three vec4 (std430):
// (translation, 0), rotation (x, y, z, w), (scale, 0).
// Palette (written by pose_palette.comp, read by the vertex shaders): per joint two mat4,
// skin = world * offset (moves a bind-space vertex) and world (the joint's own transform).
#ifndef CHAINSHIFT_RENDER_LAYOUT_H
#define CHAINSHIFT_RENDER_LAYOUT_H
#define RENDER_POSE_VEC4S_PER_JOINT 3
#define RENDER_PALETTE_MAT4S_PER_JOINT 2
// Per joint in the skeleton table: offset (inverse bind, world space) mat4, then ivec4(parent, 0, 0, 0).
#define RENDER_TABLE_BYTES_PER_JOINT 80
#endif
