// The per-frame routine (docs/method.md §6) on the CPU: source FK, root transfer, imitation with target FK,
// chain-goal scaling, IK per chain, control joints, target local TRS.
//
// Speed (issue 6) without changing a bit of the output. Every value is computed by the same float
// operations in the same order as the straightforward evaluation (glm's scalar code), so the IK
// convergence tests, which flip on the last bit near their tolerance, decide alike. The time goes
// out of the work around those operations:
// - four frames are evaluated side by side, one per SIMD lane (V4 below). The plan is the same for
//   every frame, so the lanes run in lockstep through FK, imitation and foot contact; IEEE
//   arithmetic, division and square root round each lane exactly as the scalar instruction would.
//   What depends on the data (IK iterations, control joints, rare degenerate vectors) runs per
//   frame on the scalar path afterwards;
// - each world rotation is extracted once per frame instead of once per reader; the source FK skips
//   joints nothing reads and the target computes only the world transforms something reads; rest
//   matrices and subtree ranges come from the plan;
// - translation offsets are kept, so the refresh after foot contact (the pelvis only moves) adds one
//   vector per joint instead of redoing the products;
// - the pose is built in an L1-resident buffer and copied out once; every setting comes resolved
//   in the plan (apply_settings), so a frame looks nothing up.
#include <algorithm>
#include <cfloat>
#include <cmath>
#include <cstddef>
#include <thread>

#include <glm/gtc/quaternion.hpp>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "chainshift/retarget.h"

namespace chainshift {

namespace {

inline glm::vec3 pos(const glm::mat4& m) { return glm::vec3(m[3]); }

// The world rotation of a transform: its linear part with normalized columns, as a unit quaternion.
inline glm::quat rot(const glm::mat4& m) {
  glm::mat3 r(m);
  r[0] = glm::normalize(r[0]);
  r[1] = glm::normalize(r[1]);
  r[2] = glm::normalize(r[2]);
  return glm::normalize(glm::quat_cast(r));
}

// Transform::matrix(), inlined (the same operations, so the same bits).
inline glm::mat4 local_matrix(const Transform& t) {
  glm::mat4 m = glm::mat4_cast(glm::normalize(t.rotation));
  m[0] *= t.scale.x;
  m[1] *= t.scale.y;
  m[2] *= t.scale.z;
  m[3] = glm::vec4(t.translation, 1.0f);
  return m;
}

// ---- Four lanes ----
// Each lane of V4 runs glm's scalar expression: same operations, same order.
#if defined(__SSE2__)
struct V4 {
  __m128 v;
  V4() = default;
  V4(__m128 x) : v(x) {}  // NOLINT(google-explicit-constructor)
  explicit V4(float s) : v(_mm_set1_ps(s)) {}
};
struct Mask4 {
  __m128 m;
};
inline V4 operator+(V4 a, V4 b) { return _mm_add_ps(a.v, b.v); }
inline V4 operator-(V4 a, V4 b) { return _mm_sub_ps(a.v, b.v); }
inline V4 operator*(V4 a, V4 b) { return _mm_mul_ps(a.v, b.v); }
inline V4 operator/(V4 a, V4 b) { return _mm_div_ps(a.v, b.v); }
inline V4 operator-(V4 a) { return _mm_xor_ps(a.v, _mm_set1_ps(-0.0f)); }  // negation, as -x
inline V4 sqrt4(V4 a) { return _mm_sqrt_ps(a.v); }
inline Mask4 less(V4 a, V4 b) { return {_mm_cmplt_ps(a.v, b.v)}; }
inline Mask4 less_equal(V4 a, V4 b) { return {_mm_cmple_ps(a.v, b.v)}; }
inline Mask4 greater(V4 a, V4 b) { return {_mm_cmpgt_ps(a.v, b.v)}; }
inline Mask4 operator|(Mask4 a, Mask4 b) { return {_mm_or_ps(a.m, b.m)}; }
inline Mask4 operator&(Mask4 a, Mask4 b) { return {_mm_and_ps(a.m, b.m)}; }
inline Mask4 operator~(Mask4 a) { return {_mm_xor_ps(a.m, _mm_castsi128_ps(_mm_set1_epi32(-1)))}; }
inline int lanes(Mask4 a) { return _mm_movemask_ps(a.m); }  // bit k: lane k
inline V4 select(Mask4 m, V4 a, V4 b) { return _mm_or_ps(_mm_and_ps(m.m, a.v), _mm_andnot_ps(m.m, b.v)); }
inline V4 load4(const float* p) { return _mm_loadu_ps(p); }
inline void store4(float* p, V4 a) { _mm_storeu_ps(p, a.v); }
inline void transpose4(V4& a, V4& b, V4& c, V4& d) { _MM_TRANSPOSE4_PS(a.v, b.v, c.v, d.v); }
inline float lane(V4 a, int k) {
  alignas(16) float f[4];
  _mm_store_ps(f, a.v);
  return f[k];
}
#else
struct V4 {
  float f[4];
  V4() = default;
  explicit V4(float s) : f{s, s, s, s} {}
};
struct Mask4 {
  bool m[4];
};
#define CHAINSHIFT_V4_OP(op)                                \
  inline V4 operator op(V4 a, V4 b) {                       \
    V4 r;                                                   \
    for (int i = 0; i < 4; ++i) r.f[i] = a.f[i] op b.f[i];  \
    return r;                                               \
  }
CHAINSHIFT_V4_OP(+)
CHAINSHIFT_V4_OP(-)
CHAINSHIFT_V4_OP(*)
CHAINSHIFT_V4_OP(/)
#undef CHAINSHIFT_V4_OP
#define CHAINSHIFT_MASK4_CMP(name, op)                                                \
  inline Mask4 name(V4 a, V4 b) {                                                     \
    return {{a.f[0] op b.f[0], a.f[1] op b.f[1], a.f[2] op b.f[2], a.f[3] op b.f[3]}}; \
  }
CHAINSHIFT_MASK4_CMP(less, <)
CHAINSHIFT_MASK4_CMP(less_equal, <=)
CHAINSHIFT_MASK4_CMP(greater, >)
#undef CHAINSHIFT_MASK4_CMP
inline V4 operator-(V4 a) {
  for (float& x : a.f) x = -x;
  return a;
}
inline V4 sqrt4(V4 a) {
  for (float& x : a.f) x = std::sqrt(x);
  return a;
}
inline Mask4 operator|(Mask4 a, Mask4 b) { return {{a.m[0] || b.m[0], a.m[1] || b.m[1], a.m[2] || b.m[2], a.m[3] || b.m[3]}}; }
inline Mask4 operator&(Mask4 a, Mask4 b) { return {{a.m[0] && b.m[0], a.m[1] && b.m[1], a.m[2] && b.m[2], a.m[3] && b.m[3]}}; }
inline Mask4 operator~(Mask4 a) { return {{!a.m[0], !a.m[1], !a.m[2], !a.m[3]}}; }
inline int lanes(Mask4 a) { return a.m[0] | a.m[1] << 1 | a.m[2] << 2 | a.m[3] << 3; }
inline V4 select(Mask4 m, V4 a, V4 b) {
  for (int i = 0; i < 4; ++i) a.f[i] = m.m[i] ? a.f[i] : b.f[i];
  return a;
}
inline V4 load4(const float* p) {
  V4 r;
  std::copy(p, p + 4, r.f);
  return r;
}
inline void store4(float* p, V4 a) { std::copy(a.f, a.f + 4, p); }
inline void transpose4(V4& a, V4& b, V4& c, V4& d) {
  V4* v[4] = {&a, &b, &c, &d};
  for (int i = 0; i < 4; ++i)
    for (int k = i + 1; k < 4; ++k) std::swap(v[i]->f[k], v[k]->f[i]);
}
inline float lane(V4 a, int k) { return a.f[k]; }
#endif

static_assert(sizeof(Transform) == 40 && offsetof(Transform, translation) == 0 && offsetof(Transform, rotation) == 12 &&
                  offsetof(Transform, scale) == 28,
              "Transform is read as 10 packed floats");
static_assert(sizeof(glm::quat) == 16 && offsetof(glm::quat, x) == 0 && offsetof(glm::quat, w) == 12,
              "glm::quat is stored x, y, z, w");
static_assert(sizeof(glm::mat4) == 64, "glm::mat4 is 16 packed floats, column major");

constexpr int kLanes = 4;

struct V3x4 {
  V4 x, y, z;
};
struct Q4 {
  V4 w, x, y, z;
};

inline V3x4 broadcast(const glm::vec3& v) { return {V4(v.x), V4(v.y), V4(v.z)}; }
inline Q4 broadcast(const glm::quat& q) { return {V4(q.w), V4(q.x), V4(q.y), V4(q.z)}; }

// glm's qua * qua.
inline Q4 operator*(const Q4& p, const Q4& q) {
  return {p.w * q.w - p.x * q.x - p.y * q.y - p.z * q.z, p.w * q.x + p.x * q.w + p.y * q.z - p.z * q.y,
          p.w * q.y + p.y * q.w + p.z * q.x - p.x * q.z, p.w * q.z + p.z * q.w + p.x * q.y - p.y * q.x};
}

// glm::cross.
inline V3x4 cross(const V3x4& a, const V3x4& b) { return {a.y * b.z - b.y * a.z, a.z * b.x - b.z * a.x, a.x * b.y - b.x * a.y}; }

// glm's qua * vec3.
inline V3x4 operator*(const Q4& q, const V3x4& v) {
  const V3x4 u{q.x, q.y, q.z};
  const V3x4 uv = cross(u, v), uuv = cross(u, uv);
  const V4 two(2.0f);
  return {v.x + (uv.x * q.w + uuv.x) * two, v.y + (uv.y * q.w + uuv.y) * two, v.z + (uv.z * q.w + uuv.z) * two};
}

// glm::dot(vec3, vec3).
inline V4 dot(const V3x4& a, const V3x4& b) { return (a.x * b.x + a.y * b.y) + a.z * b.z; }

// glm::normalize(qua).
inline Q4 normalize(const Q4& q) {
  const V4 len = sqrt4((q.w * q.w + q.x * q.x) + (q.y * q.y + q.z * q.z));
  const Mask4 degenerate = less_equal(len, V4(0.0f));
  const V4 inv = V4(1.0f) / len;
  return {select(degenerate, V4(1.0f), q.w * inv), select(degenerate, V4(0.0f), q.x * inv),
          select(degenerate, V4(0.0f), q.y * inv), select(degenerate, V4(0.0f), q.z * inv)};
}

// glm::inverse(qua): the conjugate over the squared norm.
inline Q4 inverse(const Q4& q) {
  const V4 n = (q.w * q.w + q.x * q.x) + (q.y * q.y + q.z * q.z);
  return {q.w / n, -q.x / n, -q.y / n, -q.z / n};
}

// chainshift::shortest_arc (ik.cpp) per lane; the lanes its scalar code treats specially (zero,
// non-finite or antiparallel vectors) are handed to it. Must stay the same arithmetic as ik.cpp's.
inline Q4 shortest_arcs(const V3x4& a, const V3x4& b) {
  const V4 la = sqrt4(dot(a, a)), lb = sqrt4(dot(b, b));
  const V3x4 u{a.x / la, a.y / la, a.z / la}, v{b.x / lb, b.y / lb, b.z / lb};
  const V4 d = dot(u, v);
  const V3x4 c = cross(u, v);
  Q4 q = normalize(Q4{V4(1.0f) + d, c.x, c.y, c.z});
  const V4 tiny(1e-20f), huge(FLT_MAX);
  const Mask4 special = less(la, tiny) | less(lb, tiny) | ~less_equal(la, huge) | ~less_equal(lb, huge) | less(d, V4(-0.999999f));
  if (const int bits = lanes(special)) {
    alignas(16) float w[4], x[4], y[4], z[4];
    store4(w, q.w), store4(x, q.x), store4(y, q.y), store4(z, q.z);
    for (int k = 0; k < kLanes; ++k)
      if (bits & (1 << k)) {
        const glm::quat s = shortest_arc(glm::vec3(lane(a.x, k), lane(a.y, k), lane(a.z, k)),
                                         glm::vec3(lane(b.x, k), lane(b.y, k), lane(b.z, k)));
        w[k] = s.w, x[k] = s.x, y[k] = s.y, z[k] = s.z;
      }
    q = {load4(w), load4(x), load4(y), load4(z)};
  }
  return q;
}

// ---- Lanes in memory ----
// A matrix is 16 V4, column c row r at index 4c + r; a quaternion is 4 V4 (w, x, y, z); a
// translation offset is 4 V4 (x, y, z, w). Lane k is frame k of the group.
constexpr int kMatrixFloats = 64, kQuatFloats = 16, kVec4Floats = 16;

// The pelvis's world rotation with its sideways tilt reduced (RetargetPlan::pelvis_roll_scale): the
// hip line turns about the horizontal axis across it until the sine of its angle to the horizontal
// is pelvis_roll_scale times what it was.
inline glm::quat level_hips(const RetargetPlan& plan, const glm::quat& q) {
  const glm::vec3 up = plan.target_up, line = q * plan.pelvis_hip_line;
  const float len = glm::length(line);
  const glm::vec3 across = line - up * glm::dot(line, up);
  const float flat = glm::length(across);
  if (!(len > 0.0f) || !(flat > 1e-6f * len)) return q;
  const float sine = plan.pelvis_roll_scale * glm::dot(line, up) / len;
  const glm::vec3 wanted = across / flat * std::sqrt(std::max(0.0f, 1.0f - sine * sine)) + up * sine;
  return glm::normalize(shortest_arc(line, wanted) * q);
}
inline Q4 level_hips(const RetargetPlan& plan, const Q4& q) {
  alignas(16) float w[4], x[4], y[4], z[4];
  store4(w, q.w), store4(x, q.x), store4(y, q.y), store4(z, q.z);
  for (int k = 0; k < kLanes; ++k) {
    const glm::quat l = level_hips(plan, glm::quat(w[k], x[k], y[k], z[k]));
    w[k] = l.w, x[k] = l.x, y[k] = l.y, z[k] = l.z;
  }
  return {load4(w), load4(x), load4(y), load4(z)};
}

inline V4 at(const float* m, int c, int r) { return load4(m + (4 * c + r) * 4); }
inline void put(float* m, int c, int r, V4 v) { store4(m + (4 * c + r) * 4, v); }
inline V3x4 position(const float* m) { return {at(m, 3, 0), at(m, 3, 1), at(m, 3, 2)}; }
inline Q4 load_quat(const float* q) { return {load4(q), load4(q + 4), load4(q + 8), load4(q + 12)}; }
inline void store_quat(float* q, const Q4& v) { store4(q, v.w), store4(q + 4, v.x), store4(q + 8, v.y), store4(q + 12, v.z); }

// The same matrix in every lane.
inline void broadcast(const glm::mat4& m, float* to) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r) put(to, c, r, V4(m[c][r]));
}

// One matrix per lane.
inline void gather(const glm::mat4* const m[kLanes], float* to) {
  for (int c = 0; c < 4; ++c) {
    V4 r0 = load4(&(*m[0])[c][0]), r1 = load4(&(*m[1])[c][0]), r2 = load4(&(*m[2])[c][0]), r3 = load4(&(*m[3])[c][0]);
    transpose4(r0, r1, r2, r3);
    put(to, c, 0, r0), put(to, c, 1, r1), put(to, c, 2, r2), put(to, c, 3, r3);
  }
}

// Lane k's matrix.
inline glm::mat4 lane_matrix(const float* m, int k) {
  glm::mat4 r;
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) r[c][row] = m[(4 * c + row) * 4 + k];
  return r;
}

// The translation, rotation and scale of one transform per lane.
inline void load_transforms(const Transform* const t[kLanes], V3x4& translation, Q4& rotation, V3x4& scale) {
  const float* f[4] = {&t[0]->translation.x, &t[1]->translation.x, &t[2]->translation.x, &t[3]->translation.x};
  // Floats 0-3: tx ty tz qx; 3-6: qx qy qz qw; 6-9: qw sx sy sz (all inside the 40 bytes).
  V4 tx = load4(f[0]), ty = load4(f[1]), tz = load4(f[2]), unused0 = load4(f[3]);
  transpose4(tx, ty, tz, unused0);
  translation = {tx, ty, tz};
  V4 x = load4(f[0] + 3), y = load4(f[1] + 3), z = load4(f[2] + 3), w = load4(f[3] + 3);
  transpose4(x, y, z, w);
  rotation = {w, x, y, z};
  V4 unused1 = load4(f[0] + 6), sx = load4(f[1] + 6), sy = load4(f[2] + 6), sz = load4(f[3] + 6);
  transpose4(unused1, sx, sy, sz);
  scale = {sx, sy, sz};
}

// Writes lane k's transform to to[k] for the first `count` lanes.
inline void store_transforms(const V3x4& translation, const Q4& rotation, const V3x4& scale, Transform* const to[kLanes],
                             int count) {
  // Three overlapping 16-byte stores per transform (floats 0-3, 3-6, 6-9); overlaps agree.
  V4 a0 = translation.x, a1 = translation.y, a2 = translation.z, a3 = rotation.x;
  transpose4(a0, a1, a2, a3);
  V4 b0 = rotation.x, b1 = rotation.y, b2 = rotation.z, b3 = rotation.w;
  transpose4(b0, b1, b2, b3);
  V4 c0 = rotation.w, c1 = scale.x, c2 = scale.y, c3 = scale.z;
  transpose4(c0, c1, c2, c3);
  const V4 first[4] = {a0, a1, a2, a3}, middle[4] = {b0, b1, b2, b3}, last[4] = {c0, c1, c2, c3};
  for (int k = 0; k < count; ++k) {
    float* f = &to[k]->translation.x;
    store4(f, first[k]), store4(f + 3, middle[k]), store4(f + 6, last[k]);
  }
}

// local_matrix() per lane (rotation not yet normalized), into m.
inline void local_matrices(const V3x4& t, const Q4& rotation, const V3x4& s, float* m) {
  const Q4 q = normalize(rotation);
  // glm::mat3_cast, then mat4(mat3) with its columns scaled.
  const V4 one(1.0f), two(2.0f), zero(0.0f);
  const V4 qxx = q.x * q.x, qyy = q.y * q.y, qzz = q.z * q.z, qxz = q.x * q.z, qxy = q.x * q.y, qyz = q.y * q.z;
  const V4 qwx = q.w * q.x, qwy = q.w * q.y, qwz = q.w * q.z;
  put(m, 0, 0, (one - two * (qyy + qzz)) * s.x), put(m, 0, 1, (two * (qxy + qwz)) * s.x);
  put(m, 0, 2, (two * (qxz - qwy)) * s.x), put(m, 0, 3, zero * s.x);
  put(m, 1, 0, (two * (qxy - qwz)) * s.y), put(m, 1, 1, (one - two * (qxx + qzz)) * s.y);
  put(m, 1, 2, (two * (qyz + qwx)) * s.y), put(m, 1, 3, zero * s.y);
  put(m, 2, 0, (two * (qxz + qwy)) * s.z), put(m, 2, 1, (two * (qyz - qwx)) * s.z);
  put(m, 2, 2, (one - two * (qxx + qyy)) * s.z), put(m, 2, 3, zero * s.z);
  put(m, 3, 0, t.x), put(m, 3, 1, t.y), put(m, 3, 2, t.z), put(m, 3, 3, one);
}

// rot() per lane.
inline Q4 rotations(const float* m) {
  V4 r[3][3];  // r[c][row]
  for (int c = 0; c < 3; ++c) {
    for (int row = 0; row < 3; ++row) r[c][row] = at(m, c, row);
    // glm::normalize(vec3): v * (1 / sqrt(dot(v, v))).
    const V4 s = V4(1.0f) / sqrt4((r[c][0] * r[c][0] + r[c][1] * r[c][1]) + r[c][2] * r[c][2]);
    for (int row = 0; row < 3; ++row) r[c][row] = r[c][row] * s;
  }
  // glm::quat_cast: every case computed, the scalar code's pick selected per lane.
  const V4 fx = r[0][0] - r[1][1] - r[2][2], fy = r[1][1] - r[0][0] - r[2][2];
  const V4 fz = r[2][2] - r[0][0] - r[1][1], fw = r[0][0] + r[1][1] + r[2][2];
  const Mask4 g1 = greater(fx, fw);
  V4 biggest = select(g1, fx, fw);
  const Mask4 g2 = greater(fy, biggest);
  biggest = select(g2, fy, biggest);
  const Mask4 g3 = greater(fz, biggest);
  biggest = select(g3, fz, biggest);
  const V4 big = sqrt4(biggest + V4(1.0f)) * V4(0.5f);
  const V4 mult = V4(0.25f) / big;
  const V4 a = (r[1][2] - r[2][1]) * mult, b = (r[2][0] - r[0][2]) * mult, c = (r[0][1] - r[1][0]) * mult;
  const V4 d = (r[0][1] + r[1][0]) * mult, e = (r[2][0] + r[0][2]) * mult, f = (r[1][2] + r[2][1]) * mult;
  return normalize(Q4{select(g3, c, select(g2, b, select(g1, a, big))), select(g3, e, select(g2, d, select(g1, big, a))),
                      select(g3, f, select(g2, big, select(g1, d, b))), select(g3, big, select(g2, f, select(g1, e, c)))});
}

// r = a * b per lane, exactly as glm's operator* computes it: element (c, row) is
// ((a[0][row] b[c][0] + a[1][row] b[c][1]) + a[2][row] b[c][2]) + a[3][row] b[c][3]. With `offset`, also
// keeps the translation column's first three terms: for an affine b (b[3][3] = 1) the translation is
// offset + a[3], so when a parent only moves (its linear part unchanged), its children move by that
// one sum (refresh_translations_below).
template <class B>
inline void mul_lanes_by(const float* a, const B& b, float* r, float* offset) {
  V4 am[4][4];  // a, read once (r may not alias it, but the compiler cannot know)
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row) am[c][row] = at(a, c, row);
  for (int c = 0; c < 4; ++c) {
    const V4 b0 = b(c, 0), b1 = b(c, 1), b2 = b(c, 2), b3 = b(c, 3);
    for (int row = 0; row < 4; ++row) {
      const V4 s = am[0][row] * b0 + am[1][row] * b1 + am[2][row] * b2;
      if (c == 3 && offset) store4(offset + 4 * row, s);
      put(r, c, row, s + am[3][row] * b3);
    }
  }
}
inline void mul_lanes(const float* a, const float* b, float* r, float* offset) {
  mul_lanes_by(a, [b](int c, int row) { return at(b, c, row); }, r, offset);
}
// The same with the same b in every lane.
inline void mul_lanes(const float* a, const glm::mat4& b, float* r, float* offset) {
  mul_lanes_by(a, [&b](int c, int row) { return V4(b[c][row]); }, r, offset);
}

// ---- One frame at a time (the data-dependent part) ----

// r = a * b exactly as glm's operator* (see mul_lanes), with the translation offset kept.
inline void mul(const glm::mat4& a, const glm::mat4& b, glm::mat4& r, glm::vec4* offset = nullptr) {
  const V4 a0 = load4(&a[0][0]), a1 = load4(&a[1][0]), a2 = load4(&a[2][0]), a3 = load4(&a[3][0]);
  for (int c = 0; c < 4; ++c) {
    const float* bc = &b[c][0];
    V4 s = a0 * V4(bc[0]) + a1 * V4(bc[1]) + a2 * V4(bc[2]);
    if (c == 3 && offset) store4(&(*offset)[0], s);
    s = s + a3 * V4(bc[3]);
    store4(&r[c][0], s);
  }
}

inline const glm::mat4& parent_world(const RetargetPlan& plan, const glm::mat4* world, int j) {
  const int p = plan.target_parents[j];
  return p >= 0 ? world[p] : plan.target_ancestor[0];
}

// World transforms of the target for one frame: world[j], local[j] (the matrix of out[j]) and
// offset(j) (see mul_lanes()).
struct TargetWorld {
  glm::mat4* world;
  glm::mat4* local;
  glm::mat4* offsets;  // four offsets per mat4
  glm::vec4& offset(int j) const { return offsets[j >> 2][j & 3]; }
  void update(int j, const glm::mat4& parent) const { mul(parent, local[j], world[j], &offset(j)); }
};

// Calls fn(j) for every joint below `from`, parents first.
template <class Fn>
void for_each_below(const RetargetPlan& plan, int from, const Fn& fn) {
  const int last = plan.target_subtree_last[from];
  if (plan.target_depth_first) {
    for (int j = from + 1; j <= last; ++j) fn(j);
    return;
  }
  // Parents first, subtrees not contiguous: the joints inside from's preorder interval.
  const int pre = plan.target_preorder[from], pre_end = plan.target_preorder_end[from];
  for (int j = from + 1; j <= last; ++j)
    if (plan.target_preorder[j] > pre && plan.target_preorder[j] <= pre_end) fn(j);
}

// The world transforms of every joint below `from` that the rest of the frame reads
// (target_world_late), from their kept local matrices.
void refresh_below(const RetargetPlan& plan, const TargetWorld& t, int from) {
  for_each_below(plan, from, [&](int j) {
    if (plan.target_world_late[j]) t.update(j, t.world[plan.target_parents[j]]);
  });
}

// The same when `from` only moved: every linear part below it is unchanged too, and each
// translation column is its kept offset plus the parent's translation, as mul() sums it.
void refresh_translations_below(const RetargetPlan& plan, const TargetWorld& t, int from) {
  for_each_below(plan, from, [&](int j) {
    if (plan.target_world_late[j]) t.world[j][3] = t.offset(j) + t.world[plan.target_parents[j]][3];
  });
}

// ---- Scratch ----
// FrameScratch::reserve sizes its vectors for this layout. source_world holds the lanes: source
// world matrices (per joint), target world and local matrices, target translation offsets, source
// driver rotations rot(world) * Rot(B)^-1, target inverse world rotations. target_world holds one
// frame for the scalar part: source world, target world, target local, offsets (four per mat4).
struct LaneScratch {
  float *source_world, *target_world, *target_local, *target_offset, *source_delta, *inverse_rotation;
};
struct FrameTables {
  glm::mat4* source_world;
  TargetWorld target;
};

size_t lane_scratch_mat4s(const RetargetPlan& plan) { return 5 * static_cast<size_t>(plan.source_joints) + 10 * static_cast<size_t>(plan.target_joints); }
size_t frame_scratch_mat4s(const RetargetPlan& plan) {
  return static_cast<size_t>(plan.source_joints) + 2 * static_cast<size_t>(plan.target_joints) + (plan.target_joints + 3) / 4;
}

LaneScratch lane_scratch(const RetargetPlan& plan, FrameScratch& sc) {
  float* f = &sc.source_world[0][0][0];
  const size_t ns = plan.source_joints, nt = plan.target_joints;
  LaneScratch l;
  l.source_world = f, f += ns * kMatrixFloats;
  l.target_world = f, f += nt * kMatrixFloats;
  l.target_local = f, f += nt * kMatrixFloats;
  l.target_offset = f, f += nt * kVec4Floats;
  l.source_delta = f, f += ns * kQuatFloats;
  l.inverse_rotation = f;
  return l;
}

FrameTables frame_tables(const RetargetPlan& plan, FrameScratch& sc) {
  glm::mat4* m = sc.target_world.data();
  const int ns = plan.source_joints, nt = plan.target_joints;
  return {m, {m + ns, m + ns + nt, m + ns + 2 * nt}};
}

// What follows imitation for one frame, when it involves control joints or IK: control joints,
// foot contact (when `contact`), chain-goal scaling and IK, foot contact again after IK, control
// joints again.
void finish_frame(const RetargetPlan& plan, bool contact, const glm::mat4* sw, const TargetWorld& t, Transform* out,
                  FrameScratch& sc, const glm::vec4* plant) {
  glm::mat4* tw = t.world;
  glm::mat4* tl = t.local;
  const glm::quat M = plan.source_to_target;
  // Sets out[j]'s matrix and world transform, then refreshes the joints below it.
  auto set_local = [&](int j, const glm::mat4& pw) {
    tl[j] = local_matrix(out[j]);
    t.update(j, pw);
    refresh_below(plan, t, j);
  };
  // Attached limbs move with the joint they hang from, then control joints follow their limbs (before
  // the feet are measured: the robot's feet are controls).
  auto follow_controls = [&] {
    for (const auto& a : plan.attachments) {
      const glm::mat4& pw = parent_world(plan, tw, a.joint);
      out[a.joint].translation = glm::vec3(glm::inverse(pw) * (tw[a.to] * glm::vec4(a.offset, 1.0f)));
      set_local(a.joint, pw);
    }
    for (const auto& c : plan.controls) {
      const glm::mat4 want = tw[c.limb] * c.rest_relative;
      const glm::mat4& pw = parent_world(plan, tw, c.joint);
      out[c.joint] = Transform::from_matrix(glm::inverse(pw) * want);
      set_local(c.joint, pw);
    }
  };
  // The pelvis moves by `shift` (world); everything below it moves without turning.
  auto move_pelvis = [&](const glm::vec3& shift) {
    const int pj = plan.target_pelvis;
    const glm::mat4& pw = parent_world(plan, tw, pj);
    out[pj].translation += glm::vec3(glm::inverse(pw) * glm::vec4(shift, 0.0f));
    tl[pj] = local_matrix(out[pj]);
    t.update(pj, pw);
    refresh_translations_below(plan, t, pj);
  };
  // Foot contact: the pelvis moves along up so the lowest foot (each from its rest height) is as high
  // above the floor as the source's (scaled).
  auto ground_feet = [&] {
    follow_controls();
    float s_low = 3.4e38f, t_low = 3.4e38f;
    for (size_t k = 0; k < plan.source_feet.size(); ++k)
      s_low = std::min(s_low, glm::dot(pos(sw[plan.source_feet[k]]), plan.source_up) - plan.source_foot_rest[k]);
    for (size_t k = 0; k < plan.target_feet.size(); ++k)
      t_low = std::min(t_low, glm::dot(pos(tw[plan.target_feet[k]]), plan.target_up) - plan.target_foot_rest[k]);
    const float want = plan.target_floor + (s_low - plan.source_floor) * plan.pelvis_ratio * plan.root_rules.vertical_scale;
    move_pelvis(plan.target_up * (want - t_low));
  };
  if (contact) ground_feet();
  else if (!plan.attachments.empty()) follow_controls();
  // Planted feet carry the body (follow_plants): the pelvis moves horizontally by the shift that
  // plant_targets found, so a held foot is reached by moving the body, not by bending the leg (IK is
  // left the difference between two planted feet).
  if (plant && plant[plan.ik_chains.size()] != glm::vec4(0.0f)) {
    move_pelvis(glm::vec3(plant[plan.ik_chains.size()]));
    follow_controls();
  }
  // Chain-goal scaling and IK, chains in hierarchy order.
  bool solved = false;
  for (size_t ci = 0; ci < plan.ik_chains.size(); ++ci) {
    const RetargetPlan::IkChain& chain = plan.ik_chains[ci];
    if (!chain.solve) continue;
    const int* nodes = plan.ik_joints.data() + chain.first;
    const int n = chain.count;
    auto node_world = [&](int k) -> glm::mat4 {
      if (k == n - 1 && chain.virtual_control >= 0) {
        const auto& c = plan.controls[chain.virtual_control];
        return tw[c.limb] * c.rest_relative;
      }
      return tw[nodes[k]];
    };
    const glm::vec3 rt = pos(tw[nodes[0]]);
    const glm::vec3 ts = pos(sw[chain.source_end]), rs = pos(sw[chain.source_root]);
    const float k = 1.0f + chain.d * (chain.length_ratio - 1.0f);
    const Anchor anchor = chain.anchor;
    glm::vec3 goal;
    if (anchor == Anchor::kContact) {
      goal = pos(node_world(n - 1));
      if (!plant || plant[ci].w <= 0.0f) continue;  // the imitated pose stands
    } else if (anchor == Anchor::kWorld) {
      // The source's end position carried into the target's world (same canonical point), then
      // scaled about this frame's chain root.
      const glm::vec3 world_goal = plan.target_origin + (M * (ts - plan.source_origin)) * plan.height_ratio;
      goal = rt + (world_goal - rt) * k;
    } else {
      goal = rt + (M * (ts - rs)) * (plan.height_ratio * k);
      if (anchor == Anchor::kFloor) {
        const float source_above = glm::dot(ts, plan.source_up) - plan.source_floor - chain.source_end_rest_height;
        const float above = chain.target_end_rest_height + source_above * plan.pelvis_ratio * plan.root_rules.vertical_scale;
        goal += plan.target_up * (plan.target_floor + above - glm::dot(goal, plan.target_up));
      }
    }
    // Planting: the goal moves toward where the foot landed, horizontally, by the plant's weight.
    if (plant && plant[ci].w > 0.0f) {
      glm::vec3 landed(plant[ci]);
      landed += plan.target_up * (glm::dot(goal, plan.target_up) - glm::dot(landed, plan.target_up));
      goal += (landed - goal) * plant[ci].w;
    }
    for (int q = 0; q < n; ++q) sc.points[q] = pos(node_world(q));
    for (int q = 0; q + 1 < n; ++q) sc.lengths[q] = glm::length(sc.points[q + 1] - sc.points[q]);
    IkParams params;
    params.iterations = chain.iterations;
    params.tolerance = chain.tolerance;
    solve_ik(chain.solver, {sc.points.data(), static_cast<size_t>(n)}, {sc.lengths.data(), static_cast<size_t>(n - 1)}, goal, params);
    solved = true;
    // Positions back to rotations: a minimal swing per joint keeps its twist.
    for (int q = 0; q + 1 < n; ++q) {
      const int j = nodes[q];
      if (chain.virtual_end && q == n - 1) break;
      const glm::vec3 current = pos(node_world(q + 1)) - pos(tw[j]);
      const glm::vec3 wanted = sc.points[q + 1] - sc.points[q];
      if (glm::length(current) < 1e-12f || glm::length(wanted) < 1e-12f) continue;
      const glm::quat swing = shortest_arc(current, wanted);
      const glm::mat4& pw = parent_world(plan, tw, j);
      out[j].rotation = glm::normalize(glm::inverse(rot(pw)) * swing * rot(tw[j]));
      set_local(j, pw);
    }
  }
  // IK moved the feet (a goal scaled from the source's may lie below the floor): ground them again.
  // A vertical shift of the whole body, so no limb direction changes.
  if (solved && plan.root_rules.foot_contact) ground_feet();
  // Toes follow the floor (ChainSettings::toe_floor): on planted frames the foot turns about the
  // ankle, in the vertical plane through ankle and toe, toward the target toe's rest height plus the
  // source toe's height above its own ground (scaled), by the plant's weight.
  for (size_t ci = 0; plant && ci < plan.ik_chains.size(); ++ci) {
    const RetargetPlan::IkChain& chain = plan.ik_chains[ci];
    if (!chain.toe_floor || plant[ci].w <= 0.0f) continue;
    const int ankle = plan.ik_joints[chain.first + chain.count - 1];
    const glm::vec3 a = pos(tw[ankle]), toe = pos(tw[chain.target_toe]);
    const glm::vec3 up = plan.target_up;
    const glm::vec3 bone = toe - a;
    const float length = glm::length(bone);
    glm::vec3 flat = bone - up * glm::dot(bone, up);
    if (!(length > 0.0f) || glm::length(flat) <= 1e-6f * length) continue;
    flat = glm::normalize(flat);
    const float source_above = glm::dot(pos(sw[chain.source_toe]), plan.source_up) - chain.source_toe_ground;
    const float height = plan.target_floor + chain.target_toe_rest_height + source_above * plan.pelvis_ratio * plan.root_rules.vertical_scale;
    const float drop = std::clamp(height - glm::dot(a, up), -length, length);
    const glm::vec3 wanted = flat * std::sqrt(std::max(0.0f, length * length - drop * drop)) + up * drop;
    const glm::vec3 blended = bone + (wanted - bone) * plant[ci].w;
    if (glm::length(blended) < 1e-12f) continue;
    const glm::quat swing = shortest_arc(bone, blended);
    const glm::mat4& pw = parent_world(plan, tw, ankle);
    out[ankle].rotation = glm::normalize(glm::inverse(rot(pw)) * swing * rot(tw[ankle]));
    set_local(ankle, pw);
  }
  // Control joints follow their limbs rigidly.
  follow_controls();
}

// Frames source[0..3] (repeats allowed) side by side; writes out[k] for k < count.
// `plant[k]`: frame k's row of plant_targets (or null: no planting). `late_only`: only the joints
// whose world transform the frame reads after imitation (target_world_late: the pelvis, feet, IK
// chains, controls and their ancestors) are evaluated and written.
void evaluate_frames(const RetargetPlan& plan, const Transform* const source[kLanes], const glm::mat4* const source_ancestor[kLanes],
                     Transform* const out[kLanes], int count, FrameScratch& sc, const glm::vec4* const plant[kLanes] = nullptr,
                     bool late_only = false) {
  const int nt = plan.target_joints;
  // Sizes: checked by the public entry points (retarget_frame, retarget_clip: validate()).
  const LaneScratch l = lane_scratch(plan, sc);
  auto source_world = [&](int j) { return l.source_world + static_cast<size_t>(j) * kMatrixFloats; };
  auto target_world = [&](int j) { return l.target_world + static_cast<size_t>(j) * kMatrixFloats; };
  auto target_local = [&](int j) { return l.target_local + static_cast<size_t>(j) * kMatrixFloats; };
  auto target_offset = [&](int j) { return l.target_offset + static_cast<size_t>(j) * kVec4Floats; };

  // Source FK of the joints the frame reads.
  alignas(16) float ancestor_lanes[kMatrixFloats], local[kMatrixFloats];
  gather(source_ancestor, ancestor_lanes);
  for (int j : plan.source_fk_joints) {
    const Transform* const t[kLanes] = {&source[0][j], &source[1][j], &source[2][j], &source[3][j]};
    V3x4 translation, scale;
    Q4 rotation;
    load_transforms(t, translation, rotation, scale);
    local_matrices(translation, rotation, scale, local);
    const int p = plan.source_parents[j];
    mul_lanes(p >= 0 ? source_world(p) : ancestor_lanes, local, source_world(j), nullptr);
  }
  for (int d : plan.source_drivers)
    store_quat(l.source_delta + d * kQuatFloats, rotations(source_world(d)) * broadcast(plan.source_bind_inverse[d]));

  const glm::quat M = plan.source_to_target;
  const Q4 m = broadcast(M);
  const glm::mat4& ancestor = plan.target_ancestor[0];
  alignas(16) float target_ancestor[kMatrixFloats];
  broadcast(ancestor, target_ancestor);
  Q4 ancestor_inverse_rotation = broadcast(glm::quat(1, 0, 0, 0));
  bool have_ancestor_rotation = false;
  const int pj = plan.target_pelvis;
  const int pelvis_parent = pj >= 0 && pj < nt ? plan.target_parents[pj] : -1;
  glm::mat4 pelvis_parent_inverse[kLanes];  // glm::inverse of the pelvis's parent world, per lane
  Transform pelvis[kLanes];                 // the pelvis's local transform, per lane
  Transform* const pelvis_lanes[kLanes] = {&pelvis[0], &pelvis[1], &pelvis[2], &pelvis[3]};
  // Imitation with target FK; the root (pelvis translation) first.
  for (int j = 0; j < nt; ++j) {
    if (late_only && !plan.target_world_late[j]) continue;
    const int parent = plan.target_parents[j];
    const float* pw = parent >= 0 ? target_world(parent) : target_ancestor;
    const int d = plan.driver[j];
    if (d < 0 && j != pj) {
      for (int k = 0; k < count; ++k) out[k][j] = plan.target_rest_local[j];
      if (plan.target_world_used[j]) mul_lanes(pw, plan.target_rest_matrix[j], target_world(j), target_offset(j));
    } else {
      const Transform& rest = plan.target_rest_local[j];
      V3x4 translation = broadcast(rest.translation);
      const V3x4 scale = broadcast(rest.scale);
      Q4 rotation = broadcast(rest.rotation);
      if (d >= 0) {
        Q4 delta = load_quat(l.source_delta + d * kQuatFloats);
        const int c = plan.chord_to[j];
        if (c >= 0) {
          V3x4 to = position(source_world(c)), from = position(source_world(d));
          auto toward = [&](V3x4& p, int next, float t) {
            if (next < 0) return;
            const V3x4 q = position(source_world(next));
            const V4 w(t);
            p = V3x4{p.x + (q.x - p.x) * w, p.y + (q.y - p.y) * w, p.z + (q.z - p.z) * w};
          };
          toward(from, plan.chord_from_next[j], plan.chord_from_t[j]);
          toward(to, plan.chord_to_next[j], plan.chord_to_t[j]);
          delta = shortest_arcs(delta * broadcast(plan.chord_rest[j]), V3x4{to.x - from.x, to.y - from.y, to.z - from.z}) * delta;
        }
        Q4 world_rotation = m * delta * broadcast(plan.post[j]);
        if (j == pj && plan.pelvis_roll_scale != 1.0f) world_rotation = level_hips(plan, world_rotation);
        if (parent < 0 && !have_ancestor_rotation) {
          ancestor_inverse_rotation = broadcast(glm::inverse(rot(ancestor)));
          have_ancestor_rotation = true;
        }
        const Q4 parent_inverse = parent >= 0 ? load_quat(l.inverse_rotation + parent * kQuatFloats) : ancestor_inverse_rotation;
        rotation = normalize(parent_inverse * world_rotation);
        if (plan.same_rig && plan.source_parents[d] >= 0) {
          // Same rig: the source's translation offsets from rest, per frame.
          alignas(16) float x[kLanes], y[kLanes], z[kLanes];
          for (int k = 0; k < kLanes; ++k) {
            const glm::vec3 offset = source[k][d].translation - plan.source_rest_translation[d];
            const glm::vec3 world_offset = glm::mat3(lane_matrix(source_world(plan.source_parents[d]), k)) * offset;
            glm::vec3 tr = rest.translation;
            tr += glm::inverse(glm::mat3(lane_matrix(pw, k))) * ((M * world_offset) * plan.height_ratio);
            x[k] = tr.x, y[k] = tr.y, z[k] = tr.z;
          }
          translation = {load4(x), load4(y), load4(z)};
        }
      }
      if (j == pj) {
        const RetargetPlan::RootRules& rm = plan.root_rules;
        alignas(16) float x[kLanes], y[kLanes], z[kLanes];
        const float* source_pelvis = source_world(plan.source_pelvis);
        for (int k = 0; k < kLanes; ++k) {
          pelvis_parent_inverse[k] = pelvis_parent >= 0 || k == 0 ? glm::inverse(pelvis_parent >= 0 ? lane_matrix(pw, k) : ancestor)
                                                                  : pelvis_parent_inverse[0];
          const glm::vec3 ps(source_pelvis[(4 * 3 + 0) * 4 + k], source_pelvis[(4 * 3 + 1) * 4 + k], source_pelvis[(4 * 3 + 2) * 4 + k]);
          glm::vec3 disp = ps - plan.source_pelvis_rest;
          disp -= plan.source_up * glm::dot(disp, plan.source_up);
          const float h = glm::dot(ps, plan.source_up) - plan.source_floor;
          glm::vec3 p = plan.target_pelvis_rest - plan.target_up * glm::dot(plan.target_pelvis_rest, plan.target_up);
          if (!rm.in_place) p += (M * disp) * (plan.pelvis_ratio * rm.horizontal_scale);
          p += plan.target_up * (plan.target_floor + h * plan.pelvis_ratio * rm.vertical_scale);
          const glm::vec3 tr = glm::vec3(pelvis_parent_inverse[k] * glm::vec4(p, 1.0f));
          x[k] = tr.x, y[k] = tr.y, z[k] = tr.z;
        }
        translation = {load4(x), load4(y), load4(z)};
        store_transforms(translation, rotation, scale, pelvis_lanes, kLanes);
      }
      Transform* const to[kLanes] = {out[0] + j, count > 1 ? out[1] + j : nullptr, count > 2 ? out[2] + j : nullptr,
                                     count > 3 ? out[3] + j : nullptr};
      store_transforms(translation, rotation, scale, to, count);
      local_matrices(translation, rotation, scale, target_local(j));
      if (plan.target_world_used[j]) mul_lanes(pw, target_local(j), target_world(j), target_offset(j));
    }
    if (plan.target_rotation_used[j]) store_quat(l.inverse_rotation + j * kQuatFloats, inverse(rotations(target_world(j))));
  }

  // Control joints and attached limbs follow other joints, frame by frame (finish_frame).
  const bool controls = !plan.controls.empty() || !plan.attachments.empty();
  // IK acts on a lane when a chain solves there: every frame for the method's anchors, only while
  // planted for the contact anchor (its goal is otherwise the imitated end itself).
  bool lane_ik[kLanes] = {false, false, false, false};
  for (size_t ci = 0; ci < plan.ik_chains.size(); ++ci) {
    const auto& chain = plan.ik_chains[ci];
    if (!chain.solve) continue;
    for (int k = 0; k < count; ++k)
      lane_ik[k] = lane_ik[k] || chain.anchor != Anchor::kContact || (plant && plant[k] && plant[k][ci].w > 0.0f);
  }
  for (int k = 0; k < count; ++k) {
    lane_ik[k] = lane_ik[k] || (plant && plant[k] && plant[k][plan.ik_chains.size()] != glm::vec4(0.0f));
  }
  const bool ik = lane_ik[0] || lane_ik[1] || lane_ik[2] || lane_ik[3];
  const bool contact = plan.root_rules.foot_contact;
  if (contact && !controls) {
    // Foot contact: the pelvis moves along up so the lowest foot is as high above the floor as the
    // source's (scaled); everything below it moves with it.
    V4 s_low(3.4e38f), t_low(3.4e38f);
    const V3x4 source_up = broadcast(plan.source_up), target_up = broadcast(plan.target_up);
    for (size_t k = 0; k < plan.source_feet.size(); ++k) {
      const V4 h = dot(position(source_world(plan.source_feet[k])), source_up) - V4(plan.source_foot_rest[k]);
      s_low = select(less(h, s_low), h, s_low);  // std::min
    }
    for (size_t k = 0; k < plan.target_feet.size(); ++k) {
      const V4 h = dot(position(target_world(plan.target_feet[k])), target_up) - V4(plan.target_foot_rest[k]);
      t_low = select(less(h, t_low), h, t_low);
    }
    const V4 want = V4(plan.target_floor) + (s_low - V4(plan.source_floor)) * V4(plan.pelvis_ratio) * V4(plan.root_rules.vertical_scale);
    const V4 gap = want - t_low;
    for (int k = 0; k < kLanes; ++k) {
      const glm::vec3 shift(lane(target_up.x * gap, k), lane(target_up.y * gap, k), lane(target_up.z * gap, k));
      pelvis[k].translation += glm::vec3(pelvis_parent_inverse[k] * glm::vec4(shift, 0.0f));
    }
    for (int k = 0; k < count; ++k) out[k][pj].translation = pelvis[k].translation;
    V3x4 translation, scale;
    Q4 rotation;
    load_transforms(pelvis_lanes, translation, rotation, scale);
    local_matrices(translation, rotation, scale, target_local(pj));
    mul_lanes(pelvis_parent >= 0 ? target_world(pelvis_parent) : target_ancestor, target_local(pj), target_world(pj),
              target_offset(pj));
    // Only the pelvis's translation changed: the joints below it move without turning.
    for_each_below(plan, pj, [&](int j) {
      if (!plan.target_world_late[j]) return;
      float* w = target_world(j);
      const float* o = target_offset(j);
      const float* p = target_world(plan.target_parents[j]);
      for (int row = 0; row < 4; ++row) put(w, 3, row, load4(o + 4 * row) + at(p, 3, row));
    });
  }
  if (!controls && !ik) return;

  // Control joints and IK depend on each frame's data: one frame at a time.
  const FrameTables f = frame_tables(plan, sc);
  for (int k = 0; k < count; ++k) {
    if (!controls && !lane_ik[k]) continue;  // imitation (and the lanes' foot contact) was all of it
    for (int j : plan.source_fk_joints) f.source_world[j] = lane_matrix(source_world(j), k);
    for (int j = 0; j < nt; ++j) {
      if (!plan.target_world_used[j]) continue;
      f.target.world[j] = lane_matrix(target_world(j), k);
      const float* o = target_offset(j);
      f.target.offset(j) = glm::vec4(o[k], o[4 + k], o[8 + k], o[12 + k]);
      f.target.local[j] = plan.driver[j] >= 0 || j == pj ? lane_matrix(target_local(j), k) : plan.target_rest_matrix[j];
    }
    finish_frame(plan, contact && controls, f.source_world, f.target, out[k], sc, plant ? plant[k] : nullptr);
  }
}

Status check_scratch(const RetargetPlan& plan, const FrameScratch& sc) {
  size_t longest = 0;
  for (const auto& c : plan.ik_chains) longest = std::max(longest, static_cast<size_t>(c.count));
  if (sc.source_world.size() < lane_scratch_mat4s(plan) || sc.target_world.size() < frame_scratch_mat4s(plan) ||
      sc.points.size() < longest || sc.lengths.size() < longest)
    return Error("retarget_frame: the FrameScratch is not reserved for this plan (FrameScratch::reserve)", ErrorCode::kInvalidArgument);
  return ok_status();
}

}  // namespace

void FrameScratch::reserve(const RetargetPlan& plan) {
  // See LaneScratch for the layout.
  source_world.resize(lane_scratch_mat4s(plan));
  target_world.resize(frame_scratch_mat4s(plan));
  world_rotation.clear();
  size_t longest = 0;
  for (const auto& c : plan.ik_chains) longest = std::max(longest, static_cast<size_t>(c.count));
  points.resize(longest);
  lengths.resize(longest);
}

Status retarget_frame(const RetargetPlan& plan, std::span<const Transform> source_local, const glm::mat4& source_ancestor,
                      std::span<Transform> out, FrameScratch& sc) {
  if (source_local.size() != static_cast<size_t>(plan.source_joints) || out.size() != static_cast<size_t>(plan.target_joints))
    return Error("retarget_frame: " + std::to_string(source_local.size()) + " source and " + std::to_string(out.size()) +
                     " target transforms for a plan of " + std::to_string(plan.source_joints) + " and " +
                     std::to_string(plan.target_joints) + " joints",
                 ErrorCode::kInvalidArgument);
  if (Status s = check_scratch(plan, sc); !s) return s;
  const Transform* const source[kLanes] = {source_local.data(), source_local.data(), source_local.data(), source_local.data()};
  const glm::mat4* const ancestor[kLanes] = {&source_ancestor, &source_ancestor, &source_ancestor, &source_ancestor};
  Transform* const to[kLanes] = {out.data(), nullptr, nullptr, nullptr};
  evaluate_frames(plan, source, ancestor, to, 1, sc);
  return ok_status();
}

bool plants(const RetargetPlan& plan, const std::vector<FootContact>& contacts) {
  for (const auto& chain : plan.ik_chains)
    if (chain.plant)
      for (const FootContact& c : contacts)
        if (c.joint == chain.source_end) return true;
  return false;
}

namespace {

// Source contacts that slide further than this (character heights) are not planted: the source's feet
// slide by 0.001-0.042 in cmu_01_01's contacts, KayKit's in-place Walking_A stance feet by 0.19-0.31.
constexpr float kPlantMaxSlide = 0.1f;
// Source contacts on a foot that leaves its own leg by more than this fraction of the rest distance
// between them (an IK foot authored out of the leg's reach: the Apatosaurus's front feet stand still
// for its whole Walk while its legs walk on, up to 0.2 of its height away) are not planted either:
// the source does not stand on that foot, and holding the target's there bent its legs 20-40 deg off
// the source's.
constexpr float kPlantMaxDetach = 0.1f;
// The body's shift toward planted feet fades with this half-life (seconds) while no foot is planted
// (follow_plants; 0.1, 0.25 and 1.0 s gave the same quality table within 0.02 deg).
constexpr float kFollowHalfLife = 0.25f;

// Whether the contact's foot leaves the source joint whose chord leads to it (the leg's last joint)
// by more than kPlantMaxDetach of their rest distance on any frame of the contact.
bool leaves_its_leg(const RetargetPlan& plan, const DenseClip& source, const FootContact& c) {
  int chord = -1;
  for (int j = 0; j < plan.target_joints && chord < 0; ++j)
    if (plan.chord_to[j] == c.joint && plan.chord_to_next[j] < 0 && plan.driver[j] >= 0) chord = j;
  const float rest = chord >= 0 ? glm::length(plan.chord_rest[chord]) : 0.0f;
  if (chord < 0 || rest <= 0.0f) return false;
  auto world_position = [&](int f, int joint) {
    glm::mat4 m(1.0f);
    for (int j = joint; j >= 0; j = plan.source_parents[j]) m = source.frame(f)[j].matrix() * m;
    return glm::vec3(source.ancestor_world[f] * m[3]);
  };
  // The chord's start (the leg's last joint, or a point between it and its neighbour).
  auto leg = [&](int f) {
    const glm::vec3 a = world_position(f, plan.driver[chord]);
    const int next = plan.chord_from_next[chord];
    return next >= 0 ? a + plan.chord_from_t[chord] * (world_position(f, next) - a) : a;
  };
  for (int f = c.first; f <= c.last; ++f)
    if (std::abs(glm::length(world_position(f, c.joint) - leg(f)) - rest) > kPlantMaxDetach * rest) return true;
  return false;
}

}  // namespace

// A contact of a planting chain's source end lands where the unplanted evaluation puts the chain's
// end at the contact's first frame, moved by the body's shift then; the weight is 1 from its first
// frame to its last, rising over the blend_frames frames before and falling over those after. The
// body's shift (row entry nc): the planted ends' weighted mean distance to their landing points,
// carried over frames with fewer planted feet and fading while none is planted.
std::vector<glm::vec4> plant_targets(const RetargetPlan& plan, const DenseClip& source, const std::vector<FootContact>& contacts) {
  const size_t nc = plan.ik_chains.size(), row = plant_row(plan);
  const int frames = source.frames;
  std::vector<glm::vec4> table(static_cast<size_t>(frames) * row, glm::vec4(0.0f));
  struct Planted {
    size_t chain;
    const FootContact* contact;
    int end;
    glm::vec3 landed, last_distance;
  };
  std::vector<Planted> planted;
  std::vector<std::uint8_t> needed(static_cast<size_t>(frames), 0);
  for (size_t ci = 0; ci < nc; ++ci) {
    const auto& chain = plan.ik_chains[ci];
    if (!chain.plant || chain.count <= 0) continue;
    const int end = chain.virtual_control >= 0 ? plan.controls[chain.virtual_control].joint : plan.ik_joints[chain.first + chain.count - 1];
    for (const FootContact& c : contacts) {
      if (c.joint != chain.source_end || c.first < 0 || c.last >= frames || c.first > c.last) continue;
      // A foot that slides through its contact on the source (an in-place clip's stance foot,
      // carried back under a still root) has nowhere to stay: it is not planted.
      if (c.slide > kPlantMaxSlide) continue;
      if (leaves_its_leg(plan, source, c)) continue;
      planted.push_back({ci, &c, end, glm::vec3(0.0f), glm::vec3(0.0f)});
      std::fill(needed.begin() + c.first, needed.begin() + c.last + 1, std::uint8_t{1});
    }
  }
  if (planted.empty()) return table;
  // Where the unplanted evaluation puts each planting chain's end, on every planted frame, four
  // frames at a time.
  std::vector<glm::vec3> ends(static_cast<size_t>(frames) * nc, glm::vec3(0.0f));
  {
    // The planted ends depend on the legs only: a copy of the plan reduced to the joints they (and
    // foot contact, controls and attachments) read, without IK.
    const size_t nt = static_cast<size_t>(plan.target_joints);
    RetargetPlan legs = plan;
    {
      std::vector<std::uint8_t> target(nt, 0), source(static_cast<size_t>(plan.source_joints), 0);
      auto above_target = [&](int j) {
        for (; j >= 0 && !target[j]; j = plan.target_parents[j]) target[j] = 1;
      };
      auto above_source = [&](int j) {
        for (; j >= 0 && !source[j]; j = plan.source_parents[j]) source[j] = 1;
      };
      above_target(plan.target_pelvis);
      for (int j : plan.target_feet) above_target(j);
      for (const Planted& pl : planted) above_target(pl.end);
      for (const auto& c : plan.controls) above_target(c.joint), above_target(c.limb);
      for (const auto& a : plan.attachments) above_target(a.joint), above_target(a.to);
      above_source(plan.source_pelvis);
      for (int j : plan.source_feet) above_source(j);
      for (size_t j = 0; j < nt; ++j)
        if (target[j]) {
          above_source(plan.driver[j]), above_source(plan.chord_to[j]);
          if (plan.chord_from_next[j] >= 0) above_source(plan.chord_from_next[j]);
          if (plan.chord_to_next[j] >= 0) above_source(plan.chord_to_next[j]);
        }
      legs.target_world_late = target;
      legs.source_fk_joints.clear();
      for (int j = 0; j < plan.source_joints; ++j)
        if (source[j]) legs.source_fk_joints.push_back(j);
      legs.source_drivers.clear();
      for (int d : plan.source_drivers)
        if (source[d]) legs.source_drivers.push_back(d);
      for (auto& c : legs.ik_chains) c.solve = false;
    }
    FrameScratch scratch;
    scratch.reserve(legs);
    std::vector<Transform> pose(kLanes * nt);
    std::vector<glm::mat4> world(nt);
    // FK of the ends' ancestors only (parents come before their children).
    std::vector<int> fk;
    {
      std::vector<std::uint8_t> on(nt, 0);
      for (const Planted& pl : planted)
        for (int j = pl.end; j >= 0 && !on[j]; j = plan.target_parents[j]) on[j] = 1;
      for (size_t j = 0; j < nt; ++j)
        if (on[j]) fk.push_back(static_cast<int>(j));
    }
    std::vector<int> list;
    for (int f = 0; f < frames; ++f)
      if (needed[f]) list.push_back(f);
    for (size_t i = 0; i < list.size(); i += kLanes) {
      const int count = static_cast<int>(std::min<size_t>(kLanes, list.size() - i));
      const Transform* lane[kLanes];
      const glm::mat4* ancestor[kLanes];
      Transform* to[kLanes];
      for (int k = 0; k < kLanes; ++k) {
        const int f = list[i + std::min(k, count - 1)];
        lane[k] = source.frame(f).data();
        ancestor[k] = &source.ancestor_world[f];
        to[k] = pose.data() + k * nt;
      }
      evaluate_frames(legs, lane, ancestor, to, count, scratch, nullptr, true);
      for (int k = 0; k < count; ++k) {
        const Transform* p = pose.data() + k * nt;
        for (int j : fk) {
          const int parent = plan.target_parents[j];
          world[j] = (parent >= 0 ? world[parent] : plan.target_ancestor[0]) * p[j].matrix();
        }
        for (const Planted& pl : planted) ends[static_cast<size_t>(list[i + k]) * nc + pl.chain] = glm::vec3(world[pl.end][3]);
      }
    }
  }
  // The body's shift, carried from frame to frame: a new contact lands where the shifted body puts
  // its foot, so the shift never jumps. A planted foot counts fully from its first frame to its last;
  // after that it fades out over blend_frames frames with the distance it had on its last frame, so
  // the shift moves on smoothly to the feet still planted (or is carried) without following the foot
  // as it lifts.
  const bool follow = plan.root_rules.follow_plants;
  glm::vec3 shift(0.0f);
  for (int f = 0; f < frames; ++f) {
    glm::vec3 sum(0.0f);
    float weight = 0.0f;
    for (Planted& pl : planted) {
      const FootContact& c = *pl.contact;
      const int blend = plan.ik_chains[pl.chain].blend_frames;
      if (f < c.first || f > c.last + blend) continue;
      if (f <= c.last) {
        const glm::vec3 end = ends[static_cast<size_t>(f) * nc + pl.chain];
        if (f == c.first) pl.landed = end + shift;
        pl.last_distance = pl.landed - end;
        pl.last_distance -= plan.target_up * glm::dot(pl.last_distance, plan.target_up);
      }
      const float w = f <= c.last ? 1.0f : static_cast<float>(c.last + blend + 1 - f) / static_cast<float>(blend + 1);
      sum += pl.last_distance * w;
      weight += w;
    }
    if (!follow) continue;
    // Fewer than one foot's worth of weight: the rest of the shift is carried, fading while no foot
    // is planted.
    const float dt = f > 0 ? std::max(0.0f, source.times[f] - source.times[f - 1]) : 0.0f;
    const float fade = std::exp2(-dt / kFollowHalfLife);
    shift = weight >= 1.0f ? sum / weight : sum + (1.0f - weight) * fade * shift;
    table[static_cast<size_t>(f) * row + nc] = glm::vec4(shift, 0.0f);
  }
  // The foot itself is held at full weight over the whole contact (the frames the source's foot is
  // down), blending in over blend_frames before the first frame and out over those after the last:
  // a foot that still moved during its first and last contact frames slid where the source's stood.
  // Contacts of one chain whose blends overlap mix their landing points by weight, so the goal moves
  // continuously from one to the next.
  std::vector<glm::vec4> mix(static_cast<size_t>(frames) * nc, glm::vec4(0.0f));
  for (const Planted& pl : planted) {
    const FootContact& c = *pl.contact;
    const int blend = plan.ik_chains[pl.chain].blend_frames;
    const float ramp = static_cast<float>(blend + 1);
    for (int f = std::max(0, c.first - blend); f <= std::min(frames - 1, c.last + blend); ++f) {
      const float w = std::min({1.0f, static_cast<float>(f - (c.first - blend) + 1) / ramp,
                                static_cast<float>(c.last + blend - f + 1) / ramp});
      const size_t at = static_cast<size_t>(f) * nc + pl.chain;
      mix[at] += glm::vec4(pl.landed * w, w);
    }
  }
  for (int f = 0; f < frames; ++f)
    for (size_t ci = 0; ci < nc; ++ci) {
      const glm::vec4 m = mix[static_cast<size_t>(f) * nc + ci];
      if (m.w > 0.0f) table[static_cast<size_t>(f) * row + ci] = glm::vec4(glm::vec3(m) / m.w, std::min(1.0f, m.w));
    }
  return table;
}

Result<DenseClip> retarget_clip(const RetargetPlan& plan, const DenseClip& source, int threads,
                                const std::vector<FootContact>* contacts) {
  if (Status valid = validate(plan); !valid) return valid.error();
  if (source.joints != plan.source_joints)
    return Error("retarget_clip: the source clip has " + std::to_string(source.joints) + " joints, the plan's source " +
                     std::to_string(plan.source_joints),
                 ErrorCode::kInvalidArgument);
  if (source.frames < 0 || source.local.size() != static_cast<size_t>(source.frames) * source.joints ||
      source.times.size() != static_cast<size_t>(source.frames) || source.ancestor_world.size() != static_cast<size_t>(source.frames))
    return Error("retarget_clip: the source clip's arrays do not match its " + std::to_string(source.frames) + " frames",
                 ErrorCode::kInvalidArgument);
  DenseClip out;
  out.frames = source.frames;
  out.joints = plan.target_joints;
  out.times = source.times;
  out.local.resize(static_cast<size_t>(out.frames) * out.joints);
  out.ancestor_world.assign(out.frames, plan.target_ancestor[0]);
  std::vector<glm::vec4> plant;
  if (contacts && plants(plan, *contacts)) plant = plant_targets(plan, source, *contacts);
  int workers = threads > 0 ? threads : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  workers = std::max(1, std::min(workers, out.frames / 16 + 1));
  const size_t nt = static_cast<size_t>(out.joints);
  // Contiguous frame ranges: each thread streams through its own part of the input and output.
  auto run = [&](int w) {
    FrameScratch scratch;
    scratch.reserve(plan);
    const int first = static_cast<int>(static_cast<long long>(out.frames) * w / workers);
    const int last = static_cast<int>(static_cast<long long>(out.frames) * (w + 1) / workers);
    for (int f = first; f < last; f += kLanes) {
      const int count = std::min(kLanes, last - f);
      const Transform* source_local[kLanes];
      const glm::mat4* ancestor[kLanes];
      Transform* to[kLanes];
      const glm::vec4* planted[kLanes];
      for (int k = 0; k < kLanes; ++k) {
        const int frame = f + std::min(k, count - 1);  // a short last group repeats its last frame
        source_local[k] = source.frame(frame).data();
        ancestor[k] = &source.ancestor_world[frame];
        to[k] = out.local.data() + (f + k) * nt;  // only the first `count` are written
        planted[k] = plant.empty() ? nullptr : plant.data() + static_cast<size_t>(frame) * plant_row(plan);
      }
      evaluate_frames(plan, source_local, ancestor, to, count, scratch, plant.empty() ? nullptr : planted);
    }
  };
  if (workers == 1) {
    run(0);
  } else {
    std::vector<std::thread> pool;
    for (int w = 1; w < workers; ++w) pool.emplace_back(run, w);
    run(0);
    for (auto& t : pool) t.join();
  }
  return out;
}

}  // namespace chainshift
