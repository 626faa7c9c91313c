#include "chainshift/canonical.h"

#include <algorithm>
#include <cmath>
#include <cctype>
#include <limits>
#include <map>

namespace chainshift {

std::optional<glm::vec3> parse_axis(const std::string& text) {
  std::string t;
  for (char c : text) t.push_back(static_cast<char>(std::tolower(static_cast<unsigned char>(c))));
  float sign = 1.0f;
  if (!t.empty() && (t[0] == '+' || t[0] == '-')) {
    sign = t[0] == '-' ? -1.0f : 1.0f;
    t.erase(0, 1);
  }
  if (t == "x") return glm::vec3(sign, 0, 0);
  if (t == "y") return glm::vec3(0, sign, 0);
  if (t == "z") return glm::vec3(0, 0, sign);
  return std::nullopt;
}

namespace {

glm::vec3 flatten(const glm::vec3& v, const glm::vec3& up) { return v - up * glm::dot(v, up); }

glm::vec3 snap(const glm::vec3& v) {
  const float cos_snap = std::cos(glm::radians(2.0f));
  for (int a = 0; a < 3; ++a) {
    glm::vec3 axis(0.0f);
    axis[a] = 1.0f;
    const float d = glm::dot(v, axis);
    if (std::abs(d) >= cos_snap) return axis * (d > 0 ? 1.0f : -1.0f);
  }
  return v;
}

// Which side a joint's name says: +1 left, -1 right, 0 none ("Foot.L", "upperarm.l", "LeftArm",
// "leg_joint_R_1", "l_hand", "LHipJoint").
int name_side(const std::string& name) {
  std::vector<std::string> tokens;
  std::string cur;
  for (size_t i = 0; i <= name.size(); ++i) {
    const unsigned char c = i < name.size() ? static_cast<unsigned char>(name[i]) : 0;
    const bool boundary = !std::isalnum(c) || (i > 0 && std::islower(static_cast<unsigned char>(name[i - 1])) && std::isupper(c)) ||
                          (i > 0 && std::isupper(static_cast<unsigned char>(name[i - 1])) && std::isupper(c) && i + 1 < name.size() &&
                           std::islower(static_cast<unsigned char>(name[i + 1])));
    if (boundary && !cur.empty()) tokens.push_back(cur), cur.clear();
    if (std::isalnum(c)) cur.push_back(static_cast<char>(std::tolower(c)));
  }
  for (const std::string& t : tokens) {
    if (t == "l" || t == "left") return 1;
    if (t == "r" || t == "right") return -1;
  }
  return 0;
}

struct Geometry {
  const Skeleton& s;
  std::vector<glm::vec3> p;     // rest positions
  std::vector<std::uint8_t> use;  // joints that take part: no End Sites, no pole-target-like controls
  std::vector<int> shape;       // sub-tree shape id over the joints in use
  glm::vec3 up;
  float height = 1.0f, ground = 0.0f;
};

// Sub-tree shapes: two joints have the same id when their sub-trees (joints in use only) are the
// same tree up to the order of children.
std::vector<int> subtree_shapes(const Skeleton& s, const std::vector<std::uint8_t>& use) {
  const int n = s.joint_count();
  std::vector<std::vector<int>> kid_shapes(n);
  std::vector<int> shape(n, -1);
  std::map<std::vector<int>, int> ids;
  for (int j = n - 1; j >= 0; --j) {
    if (!use[j]) continue;
    std::vector<int>& k = kid_shapes[j];
    std::sort(k.begin(), k.end());
    shape[j] = ids.emplace(k, static_cast<int>(ids.size())).first->second;
    if (s.parents[j] >= 0) kid_shapes[s.parents[j]].push_back(shape[j]);
  }
  return shape;
}

void subtree(const Skeleton& s, const std::vector<std::uint8_t>& use, int j, std::vector<int>& out) {
  out.push_back(j);
  for (int c : s.children(j))
    if (use[c]) subtree(s, use, c, out);
}

// Pole-target-like controls (docs/method.md §1.1 rule 1): leaves that hang from the root or one of its
// children, far from their parent (> 25 % of the rest pose's bounding-box diagonal) and from every
// other joint (> 15 %). IK feet under the root lie next to a leg's end and stay.
std::vector<int> pole_like_joints(const Skeleton& s, const std::vector<glm::vec3>& p) {
  const int n = s.joint_count();
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(std::numeric_limits<float>::lowest());
  for (int j = 0; j < n; ++j)
    if (!s.end_site[j]) lo = glm::min(lo, p[j]), hi = glm::max(hi, p[j]);
  const float diag = glm::length(hi - lo);
  std::vector<int> far;
  std::vector<std::uint8_t> candidate(n, 0);
  for (int j = 1; j < n; ++j) {
    if (s.end_site[j]) continue;
    bool leaf = true;
    for (int c : s.children(j)) leaf = leaf && s.end_site[c];
    const int parent = s.parents[j];
    if (!leaf || !(parent == 0 || s.parents[parent] == 0)) continue;
    if (glm::length(p[j] - p[parent]) > 0.25f * diag) far.push_back(j), candidate[j] = 1;
  }
  // Far from every joint that is not itself such a leaf (pole targets come in groups).
  std::vector<int> out;
  for (int j : far) {
    bool alone = true;
    for (int k = 0; k < n && alone; ++k)
      if (!candidate[k] && !s.end_site[k] && glm::length(p[j] - p[k]) <= 0.15f * diag) alone = false;
    if (alone) out.push_back(j);
  }
  return out;
}

// The mirror-symmetry plane (docs/method.md §1.1 rule 2). Candidate planes bisect the sub-trees of any two
// siblings of the same shape; a plane costs the mean distance, capped at 10 % of height, from each
// joint's reflection to the nearest joint of the same sub-tree shape. The cheapest plane's normal is
// then refitted from the joints that reflect onto each other. Front legs reflected onto hind legs
// would take the head onto the tail, so that plane loses by itself. Returns a horizontal unit
// normal, or zero when no two sub-trees look alike.
glm::vec3 symmetry_normal(const Geometry& g, float& best_cost, std::vector<int>& mirror) {
  const Skeleton& s = g.s;
  const int n = s.joint_count();
  const float cap = 0.1f * g.height;
  best_cost = std::numeric_limits<float>::max();
  glm::vec3 best(0.0f);
  float best_offset = 0.0f;
  auto reflect_cost = [&](const glm::vec3& normal, float offset, std::vector<int>* match) {
    float total = 0.0f;
    int count = 0;
    for (int j = 0; j < n; ++j) {
      if (!g.use[j]) continue;
      const glm::vec3 r = g.p[j] - 2.0f * (glm::dot(g.p[j], normal) - offset) * normal;
      float nearest = cap;
      int which = -1;
      for (int k = 0; k < n; ++k) {
        if (!g.use[k] || g.shape[k] != g.shape[j]) continue;
        const float d = glm::length(r - g.p[k]);
        if (d < nearest) nearest = d, which = k;
      }
      if (match) (*match)[j] = which;
      total += nearest;
      ++count;
    }
    return count ? total / static_cast<float>(count) / g.height : 0.0f;
  };
  for (int parent = 0; parent < n; ++parent) {
    if (!g.use[parent]) continue;
    std::vector<int> kids;
    for (int c : s.children(parent))
      if (g.use[c]) kids.push_back(c);
    for (size_t a = 0; a < kids.size(); ++a)
      for (size_t b = a + 1; b < kids.size(); ++b) {
        if (g.shape[kids[a]] != g.shape[kids[b]]) continue;
        std::vector<int> ja, jb;
        subtree(s, g.use, kids[a], ja);
        subtree(s, g.use, kids[b], jb);
        glm::vec3 ca(0.0f), cb(0.0f);
        for (int j : ja) ca += g.p[j];
        for (int j : jb) cb += g.p[j];
        ca /= static_cast<float>(ja.size());
        cb /= static_cast<float>(jb.size());
        const glm::vec3 d = flatten(ca - cb, g.up);
        if (glm::length(d) < 1e-3f * g.height) continue;
        const glm::vec3 normal = glm::normalize(d);
        const float offset = glm::dot((ca + cb) * 0.5f, normal);
        const float cost = reflect_cost(normal, offset, nullptr);
        if (cost < best_cost - 1e-6f) best_cost = cost, best = normal, best_offset = offset;
      }
  }
  mirror.assign(n, -1);
  if (glm::length(best) == 0.0f) return best;
  reflect_cost(best, best_offset, &mirror);
  // Refit from mutual pairs, each pair counted once, weighted by its separation.
  glm::vec3 refit(0.0f);
  for (int j = 0; j < n; ++j) {
    const int m = mirror[j];
    if (m <= j || mirror[m] != j) continue;
    glm::vec3 d = flatten(g.p[j] - g.p[m], g.up);
    if (glm::dot(d, best) < 0.0f) d = -d;
    refit += d;
  }
  if (glm::length(refit) > 1e-3f * g.height) best = glm::normalize(refit);
  return best;
}

// Legs: chains (with their branch point in front) that descend at least 20 % of height to within
// 5 % of the ground. `first` indexes the chain's first joint in `nodes`; `ankle` the first node in
// the lowest third of the descent.
struct Leg {
  std::vector<int> nodes;
  size_t first = 0, ankle = 0;
};

std::vector<Leg> find_legs(const Geometry& g, const Armature& arm) {
  std::vector<Leg> legs;
  auto h = [&](int j) { return glm::dot(g.p[j], g.up); };
  for (const Chain& c : arm.chains) {
    Leg leg;
    leg.nodes = c.nodes();
    if (c.parent_chain >= 0) leg.nodes.insert(leg.nodes.begin(), g.s.parents[c.joints[0]]), leg.first = 1;
    if (leg.nodes.size() < leg.first + 2 || h(leg.nodes.back()) > g.ground + 0.05f * g.height) continue;
    float bottom = h(leg.nodes[leg.first]);
    for (size_t k = leg.first; k < leg.nodes.size(); ++k) bottom = std::min(bottom, h(leg.nodes[k]));
    const float descent = h(leg.nodes[leg.first]) - bottom;
    if (descent < 0.2f * g.height) continue;
    leg.ankle = leg.first;
    while (leg.ankle + 1 < leg.nodes.size() && h(leg.nodes[leg.ankle]) - bottom >= descent / 3.0f) ++leg.ankle;
    legs.push_back(std::move(leg));
  }
  return legs;
}

}  // namespace

CanonicalFrame canonical_frame(const Skeleton& s, const Armature& arm, const CanonicalOptions& opt) {
  CanonicalFrame f;
  const int n = s.joint_count();
  const std::vector<glm::vec3> p = rest_positions(s);
  f.up = glm::normalize(opt.up.value_or(glm::vec3(0, 1, 0)));
  float lo = std::numeric_limits<float>::max(), hi = std::numeric_limits<float>::lowest();
  for (int j = 0; j < n; ++j) {
    if (s.end_site[j]) continue;
    lo = std::min(lo, glm::dot(p[j], f.up));
    hi = std::max(hi, glm::dot(p[j], f.up));
  }
  f.height = hi > lo ? hi - lo : 1.0f;
  f.metres_per_unit = opt.units.value_or(1.0f);

  if (opt.forward) {
    f.forward = glm::normalize(flatten(*opt.forward, f.up));
  } else {
    Geometry g{s, p, std::vector<std::uint8_t>(n, 0), {}, f.up, f.height, lo};
    for (int j = 0; j < n; ++j) g.use[j] = !s.end_site[j];
    const std::vector<int> poles = pole_like_joints(s, p);
    for (int j : poles) g.use[j] = 0;
    g.shape = subtree_shapes(s, g.use);

    float cost = 0.0f;
    std::vector<int> mirror;
    glm::vec3 lateral = symmetry_normal(g, cost, mirror);
    if (glm::length(lateral) == 0.0f) {
      f.notes.push_back("no mirror-image sub-trees found: left taken from the file's +X");
      lateral = flatten(glm::vec3(1, 0, 0), f.up);
      if (glm::length(lateral) < 1e-6f) lateral = flatten(glm::vec3(0, 0, 1), f.up);
      lateral = glm::normalize(lateral);
    }
    f.symmetry_cost = cost;
    const glm::vec3 forward = glm::normalize(glm::cross(lateral, f.up));  // left x up, for left = lateral

    // Votes for the sign of forward (see the header), each in units of height, clamped to [-1, 1].
    auto along = [&](const glm::vec3& v) { return glm::dot(v, forward) / f.height; };
    auto height_of = [&](int j) { return glm::dot(p[j], f.up) - lo; };
    float extent_lo = std::numeric_limits<float>::max(), extent_hi = std::numeric_limits<float>::lowest();
    glm::vec3 centroid(0.0f);
    int used = 0;
    for (int j = 0; j < n; ++j) {
      if (!g.use[j]) continue;
      extent_lo = std::min(extent_lo, glm::dot(p[j], forward));
      extent_hi = std::max(extent_hi, glm::dot(p[j], forward));
      centroid += p[j], ++used;
    }
    centroid /= static_cast<float>(std::max(used, 1));
    const bool long_body = extent_hi - extent_lo > f.height;

    // Feet: short bones near the floor (both ends within 15 % of height of the ground, sloping by
    // less than 73 degrees, shorter than a quarter of the height, not hanging from the skeleton's
    // root) point forward: toes ahead of ankles and of IK paws.
    float toes = 0.0f;
    for (int j = 0; j < n; ++j) {
      const int parent = s.parents[j];
      if (parent <= 0 || !g.use[j] || !g.use[parent]) continue;
      if (height_of(j) > 0.15f * f.height || height_of(parent) > 0.15f * f.height) continue;
      const glm::vec3 bone = p[j] - p[parent];
      if (glm::length(bone) > 0.25f * f.height || glm::length(flatten(bone, f.up)) <= 0.3f * std::abs(glm::dot(bone, f.up))) continue;
      toes += along(bone);
    }
    // Knees, on an upright character only (a quadruped's elbows bend back and its hocks too): the
    // first joint of a leg at least 20 % of the descent below the hip lies ahead of the hip-ankle line.
    float knees = 0.0f;
    if (!long_body) {
      for (const Leg& leg : find_legs(g, arm)) {
        const int hip = leg.nodes[leg.first], ankle = leg.nodes[leg.ankle];
        const float descent = height_of(hip) - height_of(ankle);
        for (size_t k = leg.first + 1; k < leg.ankle; ++k) {
          const int knee = leg.nodes[k];
          if (height_of(hip) - height_of(knee) < 0.2f * descent) continue;
          const float t = (height_of(hip) - height_of(knee)) / std::max(descent, 1e-6f);
          knees += along(p[knee] - (p[hip] + (p[ankle] - p[hip]) * t));
          break;
        }
      }
    }
    // A long body: the end of its midline (the joints that are their own mirror image: spine, neck,
    // head, tail) that stands higher is the head's; a tail hangs lower than a head.
    float head = 0.0f;
    if (long_body) {
      std::vector<int> midline;
      for (int j = 1; j < n; ++j)
        if (g.use[j] && mirror[j] == j) midline.push_back(j);
      if (midline.size() < 2)
        for (int j = 1; j < n; ++j)
          if (g.use[j]) midline.push_back(j);
      float mid_lo = std::numeric_limits<float>::max(), mid_hi = std::numeric_limits<float>::lowest();
      for (int j : midline) mid_lo = std::min(mid_lo, glm::dot(p[j], forward)), mid_hi = std::max(mid_hi, glm::dot(p[j], forward));
      const float band = 0.1f * (mid_hi - mid_lo);
      float top_front = 0.0f, top_back = 0.0f;
      for (int j : midline) {
        const float x = glm::dot(p[j], forward);
        if (x >= mid_hi - band) top_front = std::max(top_front, height_of(j));
        if (x <= mid_lo + band) top_back = std::max(top_back, height_of(j));
      }
      head = (top_front - top_back) / f.height;
    }
    // Pole targets stand in front of the knees they aim.
    float pole_vote = 0.0f;
    for (int j : poles) pole_vote += along(p[j] - centroid);

    auto clamp1 = [](float v) { return std::clamp(v, -1.0f, 1.0f); };
    f.facing_votes = {{"toes", clamp1(toes)}, {"knees", clamp1(knees)}, {"head", clamp1(head)}, {"poles", clamp1(pole_vote)}};
    float vote = 0.0f;
    for (const auto& [cue, v] : f.facing_votes) vote += v;
    if (std::abs(vote) >= 0.02f) {
      f.forward = vote > 0.0f ? forward : -forward;
      f.forward_from_cue = true;
    } else {
      // Names break a tie that geometry leaves: joints named left lie on the left.
      const glm::vec3 left = glm::cross(f.up, forward);
      float names = 0.0f;
      for (int j = 0; j < n; ++j)
        if (g.use[j]) names += static_cast<float>(name_side(s.names[j])) * glm::dot(p[j] - centroid, left) / f.height;
      f.facing_votes.emplace_back("names", names);
      if (std::abs(names) >= 0.01f) {
        f.forward = names > 0.0f ? forward : -forward;
        f.forward_from_cue = true;
        f.notes.push_back("no clear facing cue in the geometry: forward from the joints' left/right names");
      } else {
        glm::vec3 file_forward = flatten(glm::vec3(0, 0, 1), f.up);
        if (glm::length(file_forward) < 1e-3f) file_forward = flatten(glm::vec3(0, -1, 0), f.up);
        f.forward = glm::dot(forward, file_forward) >= 0.0f ? forward : -forward;
        f.notes.push_back("no clear facing cue: forward from the file convention");
      }
    }
    // Report the votes along the forward that was chosen.
    if (glm::dot(f.forward, forward) < 0.0f)
      for (auto& vote_of_cue : f.facing_votes) vote_of_cue.second = -vote_of_cue.second;
    f.forward = snap(f.forward);
  }
  f.left = glm::normalize(glm::cross(f.up, f.forward));
  f.forward = glm::normalize(glm::cross(f.left, f.up));
  f.rotation = glm::transpose(glm::mat3(f.left, f.up, f.forward));  // rows: left, up, forward
  const glm::vec3 pelvis = p[arm.pelvis];
  f.origin = pelvis - f.up * (glm::dot(pelvis, f.up) - lo);
  return f;
}

}  // namespace chainshift
