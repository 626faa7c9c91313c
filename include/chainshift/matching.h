// Chain matching (docs/method.md §3): a closeness score between every source and target chain, computed on
// rest positions in each character's canonical frame, and the one-to-one assignment (Hungarian
// algorithm) that maximises the total score.
#pragma once

#include <string>
#include <vector>

#include <glm/glm.hpp>

#include "chainshift/armature.h"
#include "chainshift/canonical.h"

namespace chainshift {

// A character ready to be matched: skeleton, chains and canonical frame.
struct Rig {
  const Skeleton* skeleton = nullptr;
  Armature armature;
  CanonicalFrame frame;
};

// Builds chains and the canonical frame. `character` must outlive the Rig. Errors: those of
// build_armature.
Result<Rig> make_rig(const Character& character, const ArmatureOptions& armature = {}, const CanonicalOptions& canonical = {});

struct MatchWeights {
  float root = 1.0f;
  float end = 1.0f;
  float dir = 1.0f;
  float median = 1.0f;
  // Beyond docs/method.md §3: w / (1 + |L_s - L_t|), the chains' canonical lengths (heights). Without it a
  // finger chain at the wrist outscored a whole arm (cmu_01_01 <-> KayKit's clip file). 0.5 with
  // min_score 2.6: chosen by the weights study over the humans and the quadrupeds (README).
  float length = 0.5f;
  // Off by default: with any weight, renaming the joints can flip near-ties (a thumb onto a palm),
  // which breaks docs/method.md §1's invariance. The weights study (bench/weights_study) shows the body chains
  // of every bundled pair match with geometry alone.
  float name = 0.0f;
  // Pairs below this stay unmatched (the root pair never does). 2.6 with the length term: every
  // labelled body chain of the 62 ordered pairs of the weights study kept but the Apatosaurus's
  // spine-and-neck chain against the split ones, no finger or ear taking a body chain.
  float min_score = 2.6f;
};

// Parses "root=1,end=1,dir=1,median=1,length=1,name=0.1,min=2" (any subset). Errors: bad input.
Result<MatchWeights> parse_weights(const std::string& text, MatchWeights base = {});

// Canonical-frame features of one chain (units of character height).
struct ChainFeatures {
  glm::vec3 root{0.0f}, end{0.0f}, dir{0.0f}, median{0.0f};
  float length = 0.0f;  // polyline length root to end
};
ChainFeatures chain_features(const Rig& rig, int chain);

// Tokenised name similarity in [-1, 1]: Jaccard overlap of the name tokens apart from side markers
// (left/right, l/r, L/R prefixes), and -1 when the two names are on opposite sides.
float name_similarity(const std::string& a, const std::string& b);

float chain_score(const Rig& source, int source_chain, const Rig& target, int target_chain, const MatchWeights& w);

// Which side of the canonical frame a chain lies on: +1 left, -1 right, 0 the midline (the mean of
// its nodes' canonical x within kMidlineBand of 0). Matching pairs only chains of the same side.
inline constexpr float kMidlineBand = 0.02f;  // heights
int chain_side(const Rig& rig, int chain);

struct ChainPair {
  int target_chain = -1;
  int source_chain = -1;  // -1: unmatched
  float score = 0.0f;
  // score minus the best score of any other source chain for this target chain; negative when the
  // target's favourite went elsewhere.
  float confidence = 0.0f;
};

struct ChainMapping {
  std::vector<ChainPair> pairs;  // one per target chain, in target chain order
  int source_of(int target_chain) const { return pairs[target_chain].source_chain; }
};

// Scores every pair (rows: target chains, columns: source chains), forces the root chains together,
// pairs only chains of the same side (chain_side),
// and solves the assignment that maximises the total excess of the scores over w.min_score (a pair
// below it counts as unmatched, so weak pairs cannot outvote a strong one); pairs below
// w.min_score are left unmatched, the root pair excepted.
ChainMapping match_chains(const Rig& source, const Rig& target, const MatchWeights& w = {});

}  // namespace chainshift
