// The per-frame routine of docs/method.md §6 (src/core/retarget.cpp, retarget_frame) for one (job, frame)
// per invocation: source FK, root transfer, imitation with target FK, foot contact, chain-goal
// scaling, planting, IK (FABRIK, CCD or Jacobian DLS: the chain's solver) with minimal-swing
// rotation recovery, control joints, target local T/R/S.
//
// Every operation mirrors the CPU reference in the same order and float32 precision: quaternion
// extraction is glm::quat_cast's branch order, products are parenthesised as in the C++ code.
// Quaternions are vec4(x, y, z, w). The packed plan's layout is shaders/plan_layout.h, shared with
// the C++ side that writes it (src/gpu/plan_pack.cpp); every setting arrives resolved (IK on per
// chain, anchors, foot contact), so nothing here decides a rule. All reads are whole vec4 / ivec4
// values (lavapipe scalarises per-lane loads).
#version 450
#extension GL_GOOGLE_include_directive : require
#include "plan_layout.h"

// One workgroup covers frames of one job only, so the job, its plan and every loop bound are uniform
// across the workgroup: lavapipe then reads the plan tables with scalar loads and indexes the
// private arrays below without gathers. The size is a specialization constant chosen by the host:
// one SIMD vector on a CPU implementation (8 on lavapipe with 256-bit vectors: larger workgroups
// spill the private arrays out of the L2 cache and run at half the speed), 64 on a GPU.
layout(local_size_x_id = 0) in;

// The features this pipeline holds (CS_FEATURE_*, plan_layout.h), chosen by the host from the plans
// of its jobs: a branch on a feature the constant leaves out is removed when the pipeline is
// created, so its code costs nothing (lavapipe executes both sides of every branch it keeps).
#ifndef CS_FEATURES_DEFAULT
#define CS_FEATURES_DEFAULT CS_FEATURES_ALL
#endif
layout(constant_id = 1) const int kFeatures = CS_FEATURES_DEFAULT;
bool has(int feature) { return (kFeatures & feature) != 0; }

// Plan tables of every plan, concatenated. A plan is addressed by its header in plan_i.
// Uniform texel buffers (RGBA32F / RGBA32I): lavapipe fetches a texel per lane with one 16-byte
// load, where a storage buffer's per-lane vec4 costs four scalar loads in a loop over the lanes.
layout(set = 0, binding = 0) uniform samplerBuffer plan_f_texels;
layout(set = 0, binding = 1) uniform isamplerBuffer plan_i_texels;
// Two ivec4 per job: (plan header, source transform base, output transform base, first workgroup),
// (frame count, source ancestor base, 0, 0).
layout(std430, set = 0, binding = 2) readonly buffer Jobs { ivec4 jobs[]; };
// Source local T, R, S per joint per frame: three vec4 each.
layout(set = 0, binding = 3) uniform samplerBuffer source_local_texels;
layout(std430, set = 0, binding = 4) readonly buffer SourceAncestor { mat4 source_ancestor[]; };
// Target local T, R, S per joint per frame: three vec4 each.
layout(std430, set = 0, binding = 5) writeonly buffer TargetLocal { vec4 out_local[]; };
// Planting: per job frame and packed IK chain, (landing point, weight) (plan_layout.h).
layout(std430, set = 0, binding = 6) readonly buffer Plant { vec4 plant[]; };

layout(push_constant) uniform Push {
  int job_count;
  int first_group;  // of this pass
  int group_count;  // in this pass
  int unused;
} pc;

const int kMaxChainNodes = CS_MAX_CHAIN_NODES;
const int kMaxJoints = CS_MAX_JOINTS;  // per character

vec4 plan_f(int i) { return texelFetch(plan_f_texels, i); }
ivec4 plan_i(int i) { return texelFetch(plan_i_texels, i); }
vec4 source_local(int i) { return texelFetch(source_local_texels, i); }

// ---- quaternion and matrix helpers (glm semantics) ----

vec4 qmul(vec4 p, vec4 q) {
  return vec4(p.w * q.x + p.x * q.w + p.y * q.z - p.z * q.y,
              p.w * q.y + p.y * q.w + p.z * q.x - p.x * q.z,
              p.w * q.z + p.z * q.w + p.x * q.y - p.y * q.x,
              p.w * q.w - p.x * q.x - p.y * q.y - p.z * q.z);
}

vec3 qrot(vec4 q, vec3 v) {
  const vec3 u = q.xyz;
  const vec3 uv = cross(u, v);
  const vec3 uuv = cross(u, uv);
  return v + ((uv * q.w) + uuv) * 2.0;
}

vec4 qinv(vec4 q) {
  const float d = dot(q, q);
  return vec4(-q.xyz, q.w) / d;
}

vec4 qnormalize(vec4 q) {
  const float len = sqrt(dot(q, q));
  if (len <= 0.0) return vec4(0, 0, 0, 1);
  const float inv = 1.0 / len;
  return q * inv;
}

mat3 mat3_of(vec4 q) {
  const float qxx = q.x * q.x, qyy = q.y * q.y, qzz = q.z * q.z;
  const float qxz = q.x * q.z, qxy = q.x * q.y, qyz = q.y * q.z;
  const float qwx = q.w * q.x, qwy = q.w * q.y, qwz = q.w * q.z;
  return mat3(1.0 - 2.0 * (qyy + qzz), 2.0 * (qxy + qwz), 2.0 * (qxz - qwy),
              2.0 * (qxy - qwz), 1.0 - 2.0 * (qxx + qzz), 2.0 * (qyz + qwx),
              2.0 * (qxz + qwy), 2.0 * (qyz - qwx), 1.0 - 2.0 * (qxx + qyy));
}

// Transform::matrix(): T * R * S with the rotation normalised.
mat4 trs_matrix(vec3 t, vec4 r, vec3 s) {
  const mat3 m = mat3_of(qnormalize(r));
  return mat4(vec4(m[0] * s.x, 0.0), vec4(m[1] * s.y, 0.0), vec4(m[2] * s.z, 0.0), vec4(t, 1.0));
}

// glm::quat_cast(mat3).
vec4 quat_cast(mat3 m) {
  const float fx = m[0][0] - m[1][1] - m[2][2];
  const float fy = m[1][1] - m[0][0] - m[2][2];
  const float fz = m[2][2] - m[0][0] - m[1][1];
  const float fw = m[0][0] + m[1][1] + m[2][2];
  int index = 0;
  float biggest = fw;
  if (fx > biggest) { biggest = fx; index = 1; }
  if (fy > biggest) { biggest = fy; index = 2; }
  if (fz > biggest) { biggest = fz; index = 3; }
  const float value = sqrt(biggest + 1.0) * 0.5;
  const float mult = 0.25 / value;
  if (index == 0) return vec4((m[1][2] - m[2][1]) * mult, (m[2][0] - m[0][2]) * mult, (m[0][1] - m[1][0]) * mult, value);
  if (index == 1) return vec4(value, (m[0][1] + m[1][0]) * mult, (m[2][0] + m[0][2]) * mult, (m[1][2] - m[2][1]) * mult);
  if (index == 2) return vec4((m[0][1] + m[1][0]) * mult, value, (m[1][2] + m[2][1]) * mult, (m[2][0] - m[0][2]) * mult);
  return vec4((m[2][0] + m[0][2]) * mult, (m[1][2] + m[2][1]) * mult, value, (m[0][1] - m[1][0]) * mult);
}

// rot() of retarget.cpp: the rotation of an affine matrix with scale removed.
vec4 rot_of(mat4 m) {
  mat3 r = mat3(m);
  r[0] = normalize(r[0]);
  r[1] = normalize(r[1]);
  r[2] = normalize(r[2]);
  return qnormalize(quat_cast(r));
}

vec3 pos_of(mat4 m) { return m[3].xyz; }

// a * b for affine matrices (last row 0 0 0 1, as every transform here is): 36 multiply-adds
// instead of 64; the same sums as the full product, whose extra terms are exact zeros.
mat4 affine_mul(mat4 a, mat4 b) {
  const mat3 l = mat3(a);
  return mat4(vec4(l * b[0].xyz, 0.0), vec4(l * b[1].xyz, 0.0), vec4(l * b[2].xyz, 0.0), vec4(l * b[3].xyz + a[3].xyz, 1.0));
}

bool finite(float x) { return !isnan(x) && !isinf(x); }

// shortest_arc() of ik.cpp.
vec4 shortest_arc(vec3 a, vec3 b) {
  const float la = length(a), lb = length(b);
  if (la < 1e-20 || lb < 1e-20 || !finite(la) || !finite(lb)) return vec4(0, 0, 0, 1);
  const vec3 u = a / la, v = b / lb;
  const float d = dot(u, v);
  if (d < -0.999999) {
    vec3 axis = cross(vec3(1, 0, 0), u);
    if (length(axis) < 1e-3) axis = cross(vec3(0, 1, 0), u);
    // glm::angleAxis(pi, axis) in float32: cos(pi / 2) rounds to -4.371139e-8.
    return vec4(normalize(axis), -4.371139e-8);
  }
  const vec3 c = cross(u, v);
  return qnormalize(vec4(c, 1.0 + d));
}

// Transform::from_matrix: T, R, S of an affine matrix without shear.
void from_matrix(mat4 m, out vec3 t, out vec4 r, out vec3 s) {
  t = m[3].xyz;
  const vec3 c0 = m[0].xyz, c1 = m[1].xyz, c2 = m[2].xyz;
  s = vec3(length(c0), length(c1), length(c2));
  if (dot(cross(c0, c1), c2) < 0.0) s.x = -s.x;
  const mat3 rm = mat3(s.x != 0.0 ? c0 / s.x : vec3(1, 0, 0), s.y != 0.0 ? c1 / s.y : vec3(0, 1, 0),
                       s.z != 0.0 ? c2 / s.z : vec3(0, 0, 1));
  r = qnormalize(quat_cast(rm));
}

vec3 direction_or(vec3 v, vec3 fallback) {
  const float l = length(v);
  return l > 1e-20 ? v / l : fallback;
}

// ---- IK solvers of ik.cpp past trivial_cases(): m bones, p[0..m], the goal within reach ----

// solve_ccd(): each joint from the end inward turns the end onto the goal line.
void solve_ccd(inout vec3 p[kMaxChainNodes], float lengths[kMaxChainNodes], int m, vec3 goal, float tol, int iterations) {
  for (int it = 0; it < iterations; ++it) {
    if (length(p[m] - goal) <= tol) break;
    for (int k = m - 1; k >= 0; --k) {
      if (lengths[k] <= 0.0 && k + 1 < m) continue;
      const vec4 r = shortest_arc(p[m] - p[k], goal - p[k]);
      for (int q = k + 1; q <= m; ++q) p[q] = p[k] + qrot(r, p[q] - p[k]);
    }
  }
}

// glm::determinant(mat3) and glm::inverse(mat3), term for term.
float det3(mat3 m) {
  precise float d = +m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2]) - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2]) +
                    m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]);
  return d;
}
mat3 inverse3(mat3 m) {
  precise float o = 1.0 / (+m[0][0] * (m[1][1] * m[2][2] - m[2][1] * m[1][2]) - m[1][0] * (m[0][1] * m[2][2] - m[2][1] * m[0][2]) +
                           m[2][0] * (m[0][1] * m[1][2] - m[1][1] * m[0][2]));
  precise mat3 r;
  r[0][0] = +(m[1][1] * m[2][2] - m[2][1] * m[1][2]) * o;
  r[1][0] = -(m[1][0] * m[2][2] - m[2][0] * m[1][2]) * o;
  r[2][0] = +(m[1][0] * m[2][1] - m[2][0] * m[1][1]) * o;
  r[0][1] = -(m[0][1] * m[2][2] - m[2][1] * m[0][2]) * o;
  r[1][1] = +(m[0][0] * m[2][2] - m[2][0] * m[0][2]) * o;
  r[2][1] = -(m[0][0] * m[2][1] - m[2][0] * m[0][1]) * o;
  r[0][2] = +(m[0][1] * m[1][2] - m[1][1] * m[0][2]) * o;
  r[1][2] = -(m[0][0] * m[1][2] - m[1][0] * m[0][2]) * o;
  r[2][2] = +(m[0][0] * m[1][1] - m[1][0] * m[0][1]) * o;
  return r;
}

// qrot() with every product rounded on its own (no fused multiply-add), as the C++ compiles it.
// level_hips of retarget.cpp: the pelvis's world rotation with its sideways tilt reduced (the sine
// of the hip line's angle to the horizontal scaled by hip_line.w, RetargetPlan::pelvis_roll_scale).
vec4 level_hips(vec4 q, vec4 hip_line, vec3 up) {
  const vec3 line = qrot(q, hip_line.xyz);
  const float len = length(line);
  const vec3 across = line - up * dot(line, up);
  const float across_len = length(across);
  if (!(len > 0.0) || !(across_len > 1e-6 * len)) return q;
  const float sine = hip_line.w * dot(line, up) / len;
  const vec3 wanted = across / across_len * sqrt(max(0.0, 1.0 - sine * sine)) + up * sine;
  return qnormalize(qmul(shortest_arc(line, wanted), q));
}

vec3 qrot_exact(vec4 q, vec3 v) {
  precise vec3 uv = cross(q.xyz, v);
  precise vec3 uuv = cross(q.xyz, uv);
  precise vec3 r = v + ((uv * q.w) + uuv) * 2.0;
  return r;
}

// (sin x, cos x) to about 1e-7: Vulkan lets sin() and cos() be off by 2^-11 (absolute), which the
// damped least squares would carry through its iterations. Reduced to [-pi/4, pi/4], then Taylor
// series to the x^11 / x^12 terms.
vec2 sin_cos(float x) {
  const float k = round(x * 0.63661977);  // quadrant: x / (pi / 2)
  const float r = (x - k * 1.5707964) + k * 4.3711388e-8;  // pi / 2 in two parts
  const float r2 = r * r;
  const float s = r * (1.0 + r2 * (-1.6666667e-1 + r2 * (8.3333338e-3 + r2 * (-1.9841270e-4 + r2 * (2.7557319e-6 + r2 * -2.5052108e-8)))));
  const float c = 1.0 + r2 * (-0.5 + r2 * (4.1666668e-2 + r2 * (-1.3888889e-3 + r2 * (2.4801587e-5 + r2 * -2.7557319e-7))));
  const int q = int(k) & 3;
  if (q == 0) return vec2(s, c);
  if (q == 1) return vec2(c, -s);
  if (q == 2) return vec2(-s, -c);
  return vec2(-c, s);
}

// solve_jacobian(): damped least squares with ball joints, dtheta = J^T (J J^T + lambda^2 I)^-1 e;
// IkParams' default damping (0.05 of the reach: the plan carries none) and 4x the iterations.
// Every operation is `precise` (no fused multiply-add): the iterations carry each rounding on.
void solve_jacobian(inout vec3 p[kMaxChainNodes], int m, vec3 goal, float reach, float tol, int iterations) {
  precise float lambda = 0.05 * reach;
  precise float max_step = 0.25 * reach;
  const int its = iterations * 4;
  for (int it = 0; it < its; ++it) {
    precise vec3 e = goal - p[m];
    if (length(e) <= tol) break;
    if (length(e) > max_step) e *= max_step / length(e);
    precise mat3 jjt = mat3(0.0);
    for (int k = 0; k < m; ++k) {
      precise vec3 r = p[m] - p[k];
      precise float rr = dot(r, r);
      precise mat3 outer = outerProduct(r, r);
      jjt += mat3(rr) - outer;
    }
    precise mat3 a = jjt + mat3(lambda * lambda);
    if (abs(det3(a)) < 1e-30) break;
    precise vec3 y = inverse3(a) * e;
    for (int k = 0; k < m; ++k) {
      precise vec3 w = cross(p[m] - p[k], y);
      precise float angle = length(w);
      if (angle < 1e-12) continue;
      // glm::angleAxis(angle, w / angle), with sin and cos to float precision (see sin_cos).
      const vec2 sc = sin_cos(angle * 0.5);
      precise vec4 q = vec4((w / angle) * sc.x, sc.y);
      for (int j = k + 1; j <= m; ++j) {
        precise vec3 moved = p[k] + qrot_exact(q, p[j] - p[k]);
        p[j] = moved;
      }
    }
  }
}

int packed_int(int base, int k) { return plan_i(base + (k >> 2))[k & 3]; }
float packed_float(int base, int k) { return plan_f(base + (k >> 2))[k & 3]; }

// ---- per-invocation state ----

// World matrices without their constant last row (0 0 0 1): a quarter less private memory.
mat4x3 sw3[kMaxJoints];  // source world
mat4x3 tw3[kMaxJoints];  // target world
mat4 sw_get(int j) { return mat4(sw3[j]); }
mat4 tw_get(int j) { return mat4(tw3[j]); }
// Target local T, R, S, written to out_local once at the end.
vec3 lt[kMaxJoints];
vec4 lr[kMaxJoints];
vec3 ls[kMaxJoints];
int g_target_i;  // plan_i index of target joint 0 (CS_TARGET_I_SLOTS ivec4 per joint)
mat4 g_target_ancestor;

mat4 target_world(int j) { return tw_get(j); }

mat4 parent_world(int j) {
  const int p = plan_i(g_target_i + CS_TARGET_I_SLOTS * j).x;
  return p >= 0 ? tw_get(p) : g_target_ancestor;
}

mat4 out_matrix(int j) { return trs_matrix(lt[j], lr[j], ls[j]); }

// refresh_below(): every descendant of `from` (preorder interval) that the rest of the frame reads
// (the late flag: RetargetPlan::target_world_late), parents first.
void refresh_below(int from) {
  const ivec4 a = plan_i(g_target_i + CS_TARGET_I_SLOTS * from);
  const ivec4 b = plan_i(g_target_i + CS_TARGET_I_SLOTS * from + 1);
  const int pre = a.w, pre_end = b.x, last = b.y;
  for (int j = from + 1; j <= last; ++j) {
    const ivec4 aj = plan_i(g_target_i + CS_TARGET_I_SLOTS * j);
    if (aj.w <= pre || aj.w > pre_end || plan_i(g_target_i + CS_TARGET_I_SLOTS * j + 1).z == 0) continue;
    tw3[j] = mat4x3(affine_mul(tw_get(aj.x), out_matrix(j)));
  }
}

// refresh_translations_below(): the same when `from` only moved. Every linear part below it is
// unchanged, and each translation column is the parent's linear part times the kept local
// translation plus the parent's translation: the sum affine_mul() forms, at a third of the reads.
void refresh_translations_below(int from) {
  const ivec4 a = plan_i(g_target_i + CS_TARGET_I_SLOTS * from);
  const ivec4 b = plan_i(g_target_i + CS_TARGET_I_SLOTS * from + 1);
  const int pre = a.w, pre_end = b.x, last = b.y;
  for (int j = from + 1; j <= last; ++j) {
    const ivec4 aj = plan_i(g_target_i + CS_TARGET_I_SLOTS * j);
    if (aj.w <= pre || aj.w > pre_end || plan_i(g_target_i + CS_TARGET_I_SLOTS * j + 1).z == 0) continue;
    tw3[j][3] = mat3(tw3[aj.x]) * lt[j] + tw3[aj.x][3];
  }
}

void write_out(int j, vec3 t, vec4 r, vec3 s) {
  lt[j] = t;
  lr[j] = r;
  ls[j] = s;
}

void follow_controls(int control_i, int control_f, int control_count) {
  for (int c = 0; c < control_count; ++c) {
    const ivec4 ci = plan_i(control_i + CS_CONTROL_I_SLOTS * c);
    const int joint = ci.x, limb = ci.y;
    const int f = control_f + CS_CONTROL_F_SLOTS * c;
    const mat4 rest_relative = mat4(plan_f(f), plan_f(f + 1), plan_f(f + 2), plan_f(f + 3));
    const mat4 want = affine_mul(target_world(limb), rest_relative);
    const mat4 pw = parent_world(joint);
    vec3 t, s;
    vec4 r;
    from_matrix(affine_mul(inverse(pw), want), t, r, s);
    write_out(joint, t, r, s);
    tw3[joint] = mat4x3(affine_mul(pw, trs_matrix(t, r, s)));
    refresh_below(joint);
  }
}

// Foot contact (RetargetPlan::root_rules.foot_contact): the pelvis moves along up so the lowest
// foot, each measured from its rest height, is as high above the floor as the source's (scaled).
// The pelvis moves by `shift` (world); everything below it moves without turning.
void move_pelvis(int target_pelvis, vec3 shift) {
  const mat4 pw = parent_world(target_pelvis);
  lt[target_pelvis] += (inverse(pw) * vec4(shift, 0.0)).xyz;
  tw3[target_pelvis] = mat4x3(affine_mul(pw, out_matrix(target_pelvis)));
  refresh_translations_below(target_pelvis);  // as retarget.cpp's move_pelvis
}

void ground_feet(int control_i, int control_f, int control_count, int source_feet_i, int source_feet_count,
                 int source_foot_rest_f, int target_feet_i, int target_feet_count, int target_foot_rest_f, vec3 source_up,
                 vec3 target_up, float source_floor, float target_floor, float vertical_ratio, int target_pelvis) {
  if (has(CS_FEATURE_CONTROLS)) follow_controls(control_i, control_f, control_count);
  float s_low = 3.4e38, t_low = 3.4e38;
  for (int k = 0; k < source_feet_count; ++k)
    s_low = min(s_low, dot(pos_of(sw_get(packed_int(source_feet_i, k))), source_up) - packed_float(source_foot_rest_f, k));
  for (int k = 0; k < target_feet_count; ++k)
    t_low = min(t_low, dot(pos_of(target_world(packed_int(target_feet_i, k))), target_up) - packed_float(target_foot_rest_f, k));
  const float want = target_floor + (s_low - source_floor) * vertical_ratio;
  move_pelvis(target_pelvis, target_up * (want - t_low));
}

void main() {
  if (int(gl_WorkGroupID.x) >= pc.group_count) return;
  const int group = pc.first_group + int(gl_WorkGroupID.x);
  // The job holding this workgroup: the last job whose first workgroup is <= it (uniform).
  int lo = 0, hi = pc.job_count - 1;
  while (lo < hi) {
    const int mid = (lo + hi + 1) >> 1;
    if (jobs[CS_JOB_SLOTS * mid].w <= group) lo = mid;
    else hi = mid - 1;
  }
  const ivec4 job = jobs[CS_JOB_SLOTS * lo];
  const ivec4 job2 = jobs[CS_JOB_SLOTS * lo + 1];
  // Lanes past the job's last frame evaluate its last frame and write nothing, so every lane runs
  // the same loops.
  const int own_frame = (group - job.w) * int(gl_WorkGroupSize.x) + int(gl_LocalInvocationID.x);
  const bool writes = own_frame < job2.x;
  const int frame = min(own_frame, job2.x - 1);

  // Plan header (shaders/plan_layout.h).
  const int header = job.x;
  const ivec4 h0 = plan_i(header + CS_H_COUNTS);
  const ivec4 h1 = plan_i(header + CS_H_SIZES);
  const ivec4 h2 = plan_i(header + CS_H_BASE0);
  const ivec4 h3 = plan_i(header + CS_H_BASE1);
  const ivec4 h4 = plan_i(header + CS_H_BASE2);
  const ivec4 h5 = plan_i(header + CS_H_BASE3);
  const int ns = h0.x, nt = h0.y, target_pelvis = h0.z, source_pelvis = h0.w;
  const bool same_rig = (h1.x & CS_FLAG_SAME_RIG) != 0;
  const bool in_place = (h1.x & CS_FLAG_IN_PLACE) != 0;
  const bool foot_contact = (h1.x & CS_FLAG_FOOT_CONTACT) != 0;
  const int chain_count = h1.y, control_count = h1.z, source_feet_count = h1.w;
  const int target_feet_count = h2.x, fh = h2.y, source_i = h2.z;
  g_target_i = h2.w;
  const int target_f = h4.z;
  const int chain_i = h3.x, control_i = h3.y, ik_joint_i = h3.z, source_feet_i = h3.w;
  const int target_feet_i = h4.x, source_f = h4.y, chain_f = h4.w;
  const int control_f = h5.x, source_foot_rest_f = h5.y, target_foot_rest_f = h5.z;

  const vec4 M = plan_f(fh + CS_F_SOURCE_TO_TARGET);
  const vec4 f1 = plan_f(fh + CS_F_SOURCE_ORIGIN);
  const vec4 f2 = plan_f(fh + CS_F_TARGET_ORIGIN);
  const vec4 f3 = plan_f(fh + CS_F_SOURCE_PELVIS);
  const vec4 f4 = plan_f(fh + CS_F_TARGET_PELVIS);
  const vec4 f5 = plan_f(fh + CS_F_SOURCE_UP);
  const vec4 f6 = plan_f(fh + CS_F_TARGET_UP);
  const int fa0 = fh + CS_F_TARGET_ANCESTOR;
  g_target_ancestor = mat4(plan_f(fa0), plan_f(fa0 + 1), plan_f(fa0 + 2), plan_f(fa0 + 3));
  const vec3 source_origin = f1.xyz, target_origin = f2.xyz;
  const float height_ratio = f1.w, pelvis_ratio = f2.w;
  const vec3 source_pelvis_rest = f3.xyz, target_pelvis_rest = f4.xyz;
  const float source_floor = f3.w, target_floor = f4.w;
  const vec3 source_up = f5.xyz, target_up = f6.xyz;
  const float horizontal_scale = f5.w, vertical_scale = f6.w;
  const vec4 hip_line = plan_f(fh + CS_F_HIP_LINE);  // (pelvis_hip_line, pelvis_roll_scale)

  const int src = job.y * CS_TRANSFORM_SLOTS + frame * ns * CS_TRANSFORM_SLOTS;

  // Source FK.
  const mat4 source_anc = source_ancestor[job2.y + frame];
  // Only the joints a frame reads (RetargetPlan::source_fk_joints: drivers, chords, feet, IK ends
  // and their ancestors), as the CPU reference.
  for (int j = 0; j < ns; ++j) {
    const ivec4 si = plan_i(source_i + CS_SOURCE_I_SLOTS * j);
    if (si.y == 0) continue;
    const int p = si.x;
    const int o = src + CS_TRANSFORM_SLOTS * j;
    const mat4 local = trs_matrix(source_local(o).xyz, source_local(o + 1), source_local(o + 2).xyz);
    sw3[j] = mat4x3(affine_mul(p >= 0 ? sw_get(p) : source_anc, local));
  }

  // Imitation with target FK; the root (pelvis translation) first.
  for (int j = 0; j < nt; ++j) {
    const int tf = target_f + CS_TARGET_F_SLOTS * j;
    vec3 t = plan_f(tf).xyz;
    vec4 r = plan_f(tf + 1);
    const vec3 s = plan_f(tf + 2).xyz;
    const ivec4 ti = plan_i(g_target_i + CS_TARGET_I_SLOTS * j);  // parent, driver, chord_to, preorder
    const int d = ti.y;
    const bool world_used = plan_i(g_target_i + CS_TARGET_I_SLOTS * j + 1).w != 0;
    // The parent's world only where it is read: an undriven leaf keeps its rest pose.
    mat4 pw = g_target_ancestor;
    if (ti.x >= 0 && (d >= 0 || j == target_pelvis || world_used)) pw = tw_get(ti.x);
    if (d >= 0) {
      const mat4 swd = sw_get(d);
      const vec4 sf = plan_f(source_f + CS_SOURCE_F_SLOTS * d);  // bind inverse
      vec4 delta = qmul(rot_of(swd), sf);
      const int c = ti.z;
      if (c >= 0) {
        // The chord's ends, each a source joint or a point between it and a neighbour
        // (RetargetPlan::chord_from_next and chord_to_next, fractions in the .w slots).
        const vec4 chord_rest = plan_f(tf + 3);
        const ivec4 next = plan_i(g_target_i + CS_TARGET_I_SLOTS * j + 2);
        vec3 from = pos_of(swd), to = pos_of(sw_get(c));
        if (next.x >= 0) from += (pos_of(sw_get(next.x)) - from) * plan_f(tf).w;
        if (next.y >= 0) to += (pos_of(sw_get(next.y)) - to) * chord_rest.w;
        delta = qmul(shortest_arc(qrot(delta, chord_rest.xyz), to - from), delta);
      }
      vec4 world_rotation = qmul(qmul(M, delta), plan_f(tf + 4));
      if (j == target_pelvis && hip_line.w != 1.0) world_rotation = level_hips(world_rotation, hip_line, target_up);
      r = qnormalize(qmul(qinv(rot_of(pw)), world_rotation));
      const int sp = plan_i(source_i + CS_SOURCE_I_SLOTS * d).x;
      if (has(CS_FEATURE_SAME_RIG) && same_rig && sp >= 0) {
        const vec3 offset = source_local(src + CS_TRANSFORM_SLOTS * d).xyz - plan_f(source_f + CS_SOURCE_F_SLOTS * d + 1).xyz;
        const vec3 world_offset = mat3(sw_get(sp)) * offset;
        t += inverse(mat3(pw)) * (qrot(M, world_offset) * height_ratio);
      }
    }
    if (j == target_pelvis) {
      const vec3 ps = pos_of(sw_get(source_pelvis));
      vec3 disp = ps - source_pelvis_rest;
      disp -= source_up * dot(disp, source_up);
      const float h = dot(ps, source_up) - source_floor;
      vec3 p = target_pelvis_rest - target_up * dot(target_pelvis_rest, target_up);
      if (!in_place) p += qrot(M, disp) * (pelvis_ratio * horizontal_scale);
      p += target_up * (target_floor + h * pelvis_ratio * vertical_scale);
      t = (inverse(pw) * vec4(p, 1.0)).xyz;
    }
    write_out(j, t, r, s);
    // A world transform that nothing reads (RetargetPlan::target_world_used: a leaf that drives
    // nothing, no foot, IK node or control) is not stored.
    if (world_used) tw3[j] = mat4x3(affine_mul(pw, trs_matrix(t, r, s)));
  }

  // Foot contact: controls first (the robot's feet are controls), then the pelvis moves vertically.
  if (has(CS_FEATURE_FOOT_CONTACT) && foot_contact)
    ground_feet(control_i, control_f, control_count, source_feet_i, source_feet_count, source_foot_rest_f, target_feet_i,
                target_feet_count, target_foot_rest_f, source_up, target_up, source_floor, target_floor,
                pelvis_ratio * vertical_scale, target_pelvis);

  // Planted feet carry the body (follow_plants): the pelvis moves horizontally by the shift that
  // plant_targets found (the row's last entry), before IK.
  const bool planting = has(CS_FEATURE_PLANT) && job2.z != CS_NO_PLANT;
  const int plant_row = planting ? job2.z + frame * (chain_count + 1) : 0;
  if (planting) {
    const vec3 shift = plant[plant_row + chain_count].xyz;
    if (shift != vec3(0.0)) {
      move_pelvis(target_pelvis, shift);
      if (has(CS_FEATURE_CONTROLS)) follow_controls(control_i, control_f, control_count);
    }
  }

  // Chain-goal scaling and IK, chains in hierarchy order (those whose solve flag is set).
  vec3 points[kMaxChainNodes];
  float lengths[kMaxChainNodes];
  bool solved = false;
  for (int ci = 0; has(CS_FEATURE_IK) && ci < chain_count; ++ci) {
    const ivec4 ca = plan_i(chain_i + CS_CHAIN_I_SLOTS * ci);      // first (into ik joints), count, source root, source end
    const ivec4 cb = plan_i(chain_i + CS_CHAIN_I_SLOTS * ci + 1);  // virtual-end control, iterations, anchor, solve
    if (cb.w == 0) continue;
    const vec4 planted = planting ? plant[plant_row + ci] : vec4(0.0);
    // A contact-anchored goal is the imitated end itself: unplanted, the chain keeps its imitated pose.
    if (cb.z == CS_ANCHOR_CONTACT && planted.w <= 0.0) continue;
    solved = true;  // as retarget_frame: a chain that keeps its imitated pose solved nothing
    const vec4 fa = plan_f(chain_f + CS_CHAIN_F_SLOTS * ci);       // length ratio, source end rest height, target end rest height, d
    const vec4 fb = plan_f(chain_f + CS_CHAIN_F_SLOTS * ci + 1);   // tolerance
    const int first = ca.x, n = ca.y;
    const int virtual_control = cb.x, iterations = cb.y, anchor = cb.z;
    mat4 virtual_rest_relative = mat4(1.0);
    int virtual_limb = -1;
    if (virtual_control >= 0) {
      virtual_limb = plan_i(control_i + CS_CONTROL_I_SLOTS * virtual_control).y;
      const int f = control_f + CS_CONTROL_F_SLOTS * virtual_control;
      virtual_rest_relative = mat4(plan_f(f), plan_f(f + 1), plan_f(f + 2), plan_f(f + 3));
    }
    const vec3 rt = pos_of(target_world(packed_int(ik_joint_i, first)));
    const vec3 ts = pos_of(sw_get(ca.w)), rs = pos_of(sw_get(ca.z));
    const float k = 1.0 + fa.w * (fa.x - 1.0);
    vec3 goal;
    if (anchor == CS_ANCHOR_CONTACT) {
      goal = virtual_limb >= 0 ? affine_mul(target_world(virtual_limb), virtual_rest_relative)[3].xyz
                               : pos_of(target_world(packed_int(ik_joint_i, first + n - 1)));
    } else if (anchor == CS_ANCHOR_WORLD) {
      const vec3 world_goal = target_origin + (qrot(M, ts - source_origin)) * height_ratio;
      goal = rt + (world_goal - rt) * k;
    } else {
      goal = rt + (qrot(M, ts - rs)) * (height_ratio * k);
      if (anchor == CS_ANCHOR_FLOOR) {
        const float source_above = dot(ts, source_up) - source_floor - fa.y;
        const float above = fa.z + source_above * pelvis_ratio * vertical_scale;
        goal += target_up * (target_floor + above - dot(goal, target_up));
      }
    }
    // Planting: the goal moves toward where the foot landed, horizontally, by the plant's weight.
    if (planted.w > 0.0) {
      vec3 landed = planted.xyz;
      landed += target_up * (dot(goal, target_up) - dot(landed, target_up));
      goal += (landed - goal) * planted.w;
    }
    for (int q = 0; q < n; ++q) {
      const int jq = packed_int(ik_joint_i, first + q);
      points[q] = (q == n - 1 && virtual_limb >= 0) ? affine_mul(target_world(virtual_limb), virtual_rest_relative)[3].xyz
                                                    : pos_of(target_world(jq));
    }
    for (int q = 0; q + 1 < n; ++q) lengths[q] = length(points[q + 1] - points[q]);

    // solve_ik() of ik.cpp (the chain's solver); m bones, points[0..m]. trivial_cases() first, as
    // every CPU solver does: nothing to do, or an unreachable goal (a straight chain toward it).
    const int solver = plan_i(chain_i + CS_CHAIN_I_SLOTS * ci + 2).x;
    const int m = n - 1;
    float reach = 0.0;
    for (int q = 0; q < m; ++q) reach += lengths[q];
    const vec3 root = points[0];
    if (m > 0 && reach > 0.0) {
      if (length(goal - root) >= reach) {
        const vec3 fallback = direction_or(points[m] - points[0], vec3(0, 1, 0));
        const vec3 dir = direction_or(goal - points[0], fallback);
        for (int q = 0; q < m; ++q) points[q + 1] = points[q] + dir * lengths[q];
      } else if (has(CS_FEATURE_CCD) && solver == CS_SOLVER_CCD) {
        solve_ccd(points, lengths, m, goal, fb.x * reach, iterations);
      } else if (has(CS_FEATURE_JACOBIAN) && solver == CS_SOLVER_JACOBIAN) {
        solve_jacobian(points, m, goal, reach, fb.x * reach, iterations);
      } else if (has(CS_FEATURE_FABRIK)) {
        const float tol = fb.x * reach;
        for (int it = 0; it < iterations; ++it) {
          if (length(points[m] - goal) <= tol) break;
          points[m] = goal;
          for (int q = m - 1; q >= 0; --q) {
            const vec3 dq = direction_or(points[q] - points[q + 1], direction_or(points[q] - root, vec3(0, 1, 0)));
            points[q] = points[q + 1] + dq * lengths[q];
          }
          points[0] = root;
          for (int q = 0; q < m; ++q) {
            const vec3 dq = direction_or(points[q + 1] - points[q], direction_or(goal - points[q], vec3(0, 1, 0)));
            points[q + 1] = points[q] + dq * lengths[q];
          }
        }
      }
    }

    // Positions back to rotations: a minimal swing per joint keeps its twist.
    for (int q = 0; q + 1 < n; ++q) {
      const int j = packed_int(ik_joint_i, first + q);
      const int jn = packed_int(ik_joint_i, first + q + 1);
      const mat4 tj = target_world(j);
      const vec3 next = (q + 1 == n - 1 && virtual_limb >= 0) ? affine_mul(target_world(virtual_limb), virtual_rest_relative)[3].xyz
                                                              : pos_of(target_world(jn));
      const vec3 current = next - pos_of(tj);
      const vec3 wanted = points[q + 1] - points[q];
      if (length(current) < 1e-12 || length(wanted) < 1e-12) continue;
      const vec4 swing = shortest_arc(current, wanted);
      const mat4 pw = parent_world(j);
      lr[j] = qnormalize(qmul(qmul(qinv(rot_of(pw)), swing), rot_of(tj)));
      tw3[j] = mat4x3(affine_mul(pw, out_matrix(j)));
      refresh_below(j);
    }
  }

  // IK moved the feet: ground them again (a vertical shift of the whole body).
  if (has(CS_FEATURE_FOOT_CONTACT) && foot_contact && solved)
    ground_feet(control_i, control_f, control_count, source_feet_i, source_feet_count, source_foot_rest_f, target_feet_i,
                target_feet_count, target_foot_rest_f, source_up, target_up, source_floor, target_floor,
                pelvis_ratio * vertical_scale, target_pelvis);

  // Toes follow the floor (ChainSettings::toe_floor), as retarget_frame: on planted frames the foot
  // turns about the ankle toward the toe height the source's toe has above its floor.
  for (int ci = 0; planting && ci < chain_count; ++ci) {
    const ivec4 cs = plan_i(chain_i + CS_CHAIN_I_SLOTS * ci + 2);  // solver, target toe, source toe
    const vec4 planted = plant[plant_row + ci];
    if (cs.y < 0 || planted.w <= 0.0) continue;
    const ivec4 ca = plan_i(chain_i + CS_CHAIN_I_SLOTS * ci);
    const vec4 fb = plan_f(chain_f + CS_CHAIN_F_SLOTS * ci + 1);  // tolerance, source toe ground, target toe rest
    const int ankle = packed_int(ik_joint_i, ca.x + ca.y - 1);
    const mat4 ta = target_world(ankle);
    const vec3 a = pos_of(ta);
    const vec3 bone = pos_of(target_world(cs.y)) - a;
    const float bone_length = length(bone);
    vec3 across = bone - target_up * dot(bone, target_up);
    if (!(bone_length > 0.0) || length(across) <= 1e-6 * bone_length) continue;
    across = normalize(across);
    const float source_above = dot(pos_of(sw_get(cs.z)), source_up) - fb.y;
    const float toe_height = target_floor + fb.z + source_above * pelvis_ratio * vertical_scale;
    const float drop = clamp(toe_height - dot(a, target_up), -bone_length, bone_length);
    const vec3 wanted = across * sqrt(max(0.0, bone_length * bone_length - drop * drop)) + target_up * drop;
    const vec3 blended = bone + (wanted - bone) * planted.w;
    if (length(blended) < 1e-12) continue;
    const vec4 swing = shortest_arc(bone, blended);
    const mat4 pw = parent_world(ankle);
    lr[ankle] = qnormalize(qmul(qmul(qinv(rot_of(pw)), swing), rot_of(ta)));
    tw3[ankle] = mat4x3(affine_mul(pw, out_matrix(ankle)));
    refresh_below(ankle);
  }

  // Control joints follow their limbs rigidly.
  if (has(CS_FEATURE_CONTROLS)) follow_controls(control_i, control_f, control_count);

  if (!writes) return;
  const int o = job.z * CS_TRANSFORM_SLOTS + frame * nt * CS_TRANSFORM_SLOTS;
  for (int j = 0; j < nt; ++j) {
    out_local[o + CS_TRANSFORM_SLOTS * j] = vec4(lt[j], 0.0);
    out_local[o + CS_TRANSFORM_SLOTS * j + 1] = lr[j];
    out_local[o + CS_TRANSFORM_SLOTS * j + 2] = vec4(ls[j], 0.0);
  }
}
