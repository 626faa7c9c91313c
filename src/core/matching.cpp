#include "chainshift/matching.h"

#include <algorithm>
#include <cctype>
#include <cmath>
#include <set>
#include <sstream>

#include "chainshift/error.h"
#include "chainshift/hungarian.h"

namespace chainshift {

namespace {

MatchWeights parse(const std::string& text, MatchWeights w) {
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    if (item.empty()) continue;
    const auto eq = item.find('=');
    if (eq == std::string::npos) throw Error("--weights: '" + item + "' is not key=value");
    const std::string key = item.substr(0, eq);
    float value = 0.0f;
    try {
      size_t used = 0;
      value = std::stof(item.substr(eq + 1), &used);
      if (used != item.size() - eq - 1 || !std::isfinite(value)) throw std::invalid_argument("");
    } catch (const std::exception&) {
      throw Error("--weights: '" + item + "' has no valid number");
    }
    if (key == "root") w.root = value;
    else if (key == "end") w.end = value;
    else if (key == "dir") w.dir = value;
    else if (key == "median") w.median = value;
    else if (key == "length") w.length = value;
    else if (key == "name") w.name = value;
    else if (key == "min" || key == "min_score") w.min_score = value;
    else throw Error("--weights: unknown weight '" + key + "' (root, end, dir, median, length, name, min)");
  }
  return w;
}

}  // namespace

Result<MatchWeights> parse_weights(const std::string& text, MatchWeights base) {
  try {
    return parse(text, base);
  } catch (const Error& e) {
    return e;
  }
}

Result<Rig> make_rig(const Character& character, const ArmatureOptions& armature, const CanonicalOptions& canonical) {
  Rig rig;
  rig.skeleton = &character.skeleton;
  Result<Armature> built = build_armature(character, armature);
  if (!built) return built.error();
  rig.armature = std::move(built).value();
  rig.frame = canonical_frame(character.skeleton, rig.armature, canonical);
  return rig;
}

ChainFeatures chain_features(const Rig& rig, int chain) {
  const Chain& c = rig.armature.chains[chain];
  const std::vector<int> nodes = c.nodes();
  std::vector<glm::vec3> q;
  for (int j : nodes) q.push_back(rig.frame.point(glm::vec3(rig.skeleton->bind_world[j][3])));
  ChainFeatures f;
  f.root = q.front();
  f.end = q.back();
  const glm::vec3 d = f.end - f.root;
  f.dir = glm::length(d) > 1e-6f ? d / glm::length(d) : glm::vec3(0.0f);
  float total = 0.0f;
  for (size_t k = 1; k < q.size(); ++k) total += glm::length(q[k] - q[k - 1]);
  f.length = total;
  f.median = q.front();
  float walked = 0.0f;
  for (size_t k = 1; k < q.size(); ++k) {
    const float len = glm::length(q[k] - q[k - 1]);
    if (walked + len >= total / 2 && len > 0.0f) {
      f.median = q[k - 1] + (q[k] - q[k - 1]) * ((total / 2 - walked) / len);
      break;
    }
    walked += len;
  }
  return f;
}

namespace {

std::vector<std::string> tokens(const std::string& name) {
  std::vector<std::string> out;
  std::string cur;
  auto flush = [&] {
    if (!cur.empty()) out.push_back(cur), cur.clear();
  };
  for (size_t i = 0; i < name.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(name[i]);
    if (!std::isalnum(c)) {
      flush();
      continue;
    }
    if (!cur.empty()) {
      const unsigned char prev = static_cast<unsigned char>(name[i - 1]);
      const bool lower_to_upper = std::islower(prev) && std::isupper(c);
      const bool digit_edge = std::isdigit(prev) != std::isdigit(c);
      // "LHip": an upper-case letter followed by upper+lower starts a new token.
      const bool acronym_end = std::isupper(prev) && std::isupper(c) && i + 1 < name.size() &&
                               std::islower(static_cast<unsigned char>(name[i + 1]));
      if (lower_to_upper || digit_edge || acronym_end) flush();
    }
    cur.push_back(static_cast<char>(std::tolower(c)));
  }
  flush();
  return out;
}

int side_of(std::vector<std::string>& toks) {
  int side = 0;
  std::vector<std::string> rest;
  for (const std::string& t : toks) {
    if (t == "l" || t == "left") side = side ? side : 1;
    else if (t == "r" || t == "right") side = side ? side : -1;
    else rest.push_back(t);
  }
  toks = rest;
  return side;
}

}  // namespace

float name_similarity(const std::string& a, const std::string& b) {
  std::vector<std::string> ta = tokens(a), tb = tokens(b);
  const int sa = side_of(ta), sb = side_of(tb);
  if (sa && sb && sa != sb) return -1.0f;
  const std::set<std::string> A(ta.begin(), ta.end()), B(tb.begin(), tb.end());
  if (A.empty() && B.empty()) return sa == sb ? 1.0f : 0.0f;
  // A token is shared when it appears on both sides, or when one contains the other and the shorter
  // has at least 3 letters ("upperarm" and "Arm", "upleg" and "Leg").
  auto related = [](const std::string& x, const std::string& y) {
    if (x == y) return true;
    const std::string& shorter = x.size() < y.size() ? x : y;
    const std::string& longer = x.size() < y.size() ? y : x;
    return shorter.size() >= 3 && longer.find(shorter) != std::string::npos;
  };
  size_t common = 0;
  for (const auto& t : A)
    for (const auto& u : B)
      if (related(t, u)) {
        ++common;
        break;
      }
  common = std::min(common, std::min(A.size(), B.size()));
  return static_cast<float>(common) / static_cast<float>(A.size() + B.size() - common);
}

float chain_score(const Rig& source, int sc, const Rig& target, int tc, const MatchWeights& w) {
  const ChainFeatures s = chain_features(source, sc), t = chain_features(target, tc);
  float score = w.root / (1.0f + glm::length(s.root - t.root)) + w.end / (1.0f + glm::length(s.end - t.end)) +
                w.dir * glm::dot(s.dir, t.dir) + w.median / (1.0f + glm::length(s.median - t.median)) +
                w.length / (1.0f + std::abs(s.length - t.length));
  if (w.name != 0.0f)
    score += w.name * name_similarity(source.armature.chains[sc].name, target.armature.chains[tc].name);
  return score;
}

int chain_side(const Rig& rig, int chain) {
  float x = 0.0f;
  const std::vector<int> nodes = rig.armature.chains[chain].nodes();
  for (int j : nodes) x += rig.frame.point(glm::vec3(rig.skeleton->bind_world[j][3])).x;
  x /= static_cast<float>(nodes.size());
  return x > kMidlineBand ? 1 : x < -kMidlineBand ? -1 : 0;
}

ChainMapping match_chains(const Rig& source, const Rig& target, const MatchWeights& w) {
  const int ns = static_cast<int>(source.armature.chains.size());
  const int nt = static_cast<int>(target.armature.chains.size());
  std::vector<int> source_side(ns), target_side(nt);
  for (int c = 0; c < ns; ++c) source_side[c] = chain_side(source, c);
  for (int c = 0; c < nt; ++c) target_side[c] = chain_side(target, c);
  std::vector<double> score(static_cast<size_t>(nt) * ns);
  for (int t = 0; t < nt; ++t)
    for (int s = 0; s < ns; ++s) score[static_cast<size_t>(t) * ns + s] = chain_score(source, s, target, t, w);
  // The assignment maximises the excess over min_score: a pair below the threshold is worth no more
  // than leaving both chains unmatched, so two weak pairs cannot outvote one strong pair (a thumb
  // taking the spine so that the spine can take a one-joint pelvis bone).
  std::vector<double> excess(score.size());
  // Rounded to 1e-4 so that near-ties (a hand's fingers against one source finger chain) are exact
  // ties, broken by index, and float noise from a turned or rescaled source cannot flip them.
  for (size_t k = 0; k < score.size(); ++k) excess[k] = std::round(std::max(0.0, score[k] - w.min_score) * 1e4) / 1e4;
  // Sides must agree: a left chain takes a left chain, a midline chain (spine, neck, head, tail) a
  // midline chain. An ear cannot take a neck, nor a left leg a right one.
  for (int t = 0; t < nt; ++t)
    for (int s = 0; s < ns; ++s)
      if (target_side[t] != source_side[s]) excess[static_cast<size_t>(t) * ns + s] = 0.0;
  const Assignment a = solve_assignment_max_with_forced(excess, nt, ns, {{0, 0}});
  std::vector<int> row_to_col = a.row_to_col;
  // A limb is taken at its root-side chain: a source chain assigned to a target chain whose parent
  // chains (same side) are left unmatched moves up to the nearest of them when it scores above min_score there
  // and the parent's length is nearer its own (a Trex's arm took rigify's thumb, 0.04 of height
  // long, because the thumb points down like the Trex's arm; the human arm, 0.42 against 0.35,
  // stayed unmatched).
  for (bool moved = true; moved;) {
    moved = false;
    for (int t = 1; t < nt; ++t) {
      const int s = row_to_col[t];
      if (s < 0 || excess[static_cast<size_t>(t) * ns + s] <= 0.0) continue;
      const float ls = chain_features(source, s).length;
      const float lt = std::abs(chain_features(target, t).length - ls);
      for (int u = target.armature.chains[t].parent_chain; u > 0 && row_to_col[u] < 0 && target_side[u] == target_side[t];
           u = target.armature.chains[u].parent_chain) {
        if (score[static_cast<size_t>(u) * ns + s] < w.min_score || std::abs(chain_features(target, u).length - ls) >= lt)
          continue;
        row_to_col[u] = s;
        row_to_col[t] = -1;
        moved = true;
        break;
      }
    }
  }
  ChainMapping m;
  m.pairs.resize(nt);
  for (int t = 0; t < nt; ++t) {
    ChainPair& p = m.pairs[t];
    p.target_chain = t;
    const int s = row_to_col[t];
    if (s < 0) continue;
    p.score = static_cast<float>(score[static_cast<size_t>(t) * ns + s]);
    // A pair of zero excess (below min_score, or of different sides) is no pair.
    if (t != 0 && (p.score < w.min_score || target_side[t] != source_side[s])) continue;
    p.source_chain = s;
    double other = -1e30;
    for (int k = 0; k < ns; ++k)
      if (k != s) other = std::max(other, score[static_cast<size_t>(t) * ns + k]);
    p.confidence = ns > 1 ? static_cast<float>(p.score - other) : p.score;
  }
  return m;
}

}  // namespace chainshift
