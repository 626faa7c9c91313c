// Chain matching (docs/method.md §3, §7.2, §7.4): self-matches, rectangular matches, the real pairs with
// no hand mapping, invariance to axes, units, names and order, and the mapping file.
#include "chainshift/matching.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <map>
#include <memory>
#include <string>
#include <tuple>
#include <vector>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "../test_util.h"
#include "rig_transforms.h"

namespace chainshift {
namespace {

using testing::load_or_fail;
using testing::mapping_by_joint;

// A character and the skinned file of the same rig it takes its control bones from, kept alive
// together (a Rig points into its character).
struct Loaded {
  std::unique_ptr<Character> character;
  std::unique_ptr<Character> reference;
  Rig rig;
};

Loaded load_rig(const std::string& file, const char* reference = nullptr, const CanonicalOptions& co = {}) {
  Loaded l;
  l.character = std::make_unique<Character>(load_or_fail(file));
  ArmatureOptions ao;
  if (reference) {
    l.reference = std::make_unique<Character>(load_or_fail(reference));
    ao.reference = &l.reference->skeleton;
  }
  l.rig = make_rig(*l.character, ao, co).take();
  return l;
}

const char* kMannequin = "kaykit_mannequin/manny_med_mod.gltf";
const char* kKayKitAnim = "KayKit_Rig_Medium_MovementBasic.glb";


std::string chain_name(const Rig& rig, int chain) { return chain < 0 ? "-" : rig.armature.chains[chain].name; }

// ---- docs/method.md §7.2 ----

TEST(MatchChains, SelfMatchIsTheIdentity) {
  for (const testing::BundledFile& f : testing::kBundledFiles) {
    SCOPED_TRACE(f.file);
    const Loaded l = load_rig(f.file, f.reference);
    const ChainMapping m = match_chains(l.rig, l.rig);
    ASSERT_EQ(m.pairs.size(), l.rig.armature.chains.size());
    for (size_t t = 0; t < m.pairs.size(); ++t) {
      EXPECT_EQ(m.pairs[t].target_chain, static_cast<int>(t));
      EXPECT_EQ(m.source_of(static_cast<int>(t)), static_cast<int>(t))
          << chain_name(l.rig, static_cast<int>(t)) << " <- " << chain_name(l.rig, m.source_of(static_cast<int>(t)));
    }
  }
}

// Drops the named chains from a rig (its canonical frame stays what the full rig gave).
Rig without_chains(Rig rig, const std::vector<std::string>& names) {
  for (const std::string& n : names) {
    const int c = rig.armature.find_chain(n);
    EXPECT_GT(c, 0) << n;
    rig.armature.chains.erase(rig.armature.chains.begin() + c);
  }
  finalize_chains(*rig.skeleton, rig.armature, "test").take();
  return rig;
}

TEST(MatchChains, RectangularLeavesExactlyTheSurplusUnmatched) {
  struct Case {
    const char* file;
    std::vector<std::string> drop;
  };
  const Case cases[] = {
      {"cesiumman/CesiumMan.gltf", {"Skeleton_neck_joint_1", "leg_joint_R_1"}},                       // 5 vs 7
      {"cmu_01_01.bvh", {"LeftShoulder", "RThumb"}},                                                 // 9 vs 11
      {"RobotExpressive.glb", {"UpperLeg.L", "Palm1.R"}},                                            // 13 vs 15
      {"rigify_human.glb", {"spine.004", "thigh.R", "heel.02.L"}},                                   // 24 vs 27
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.file);
    const Loaded l = load_rig(c.file);
    const Rig& full = l.rig;
    const Rig part = without_chains(full, c.drop);
    ASSERT_EQ(part.armature.chains.size() + c.drop.size(), full.armature.chains.size());

    // Fewer target chains: the dropped ones are the source chains left over.
    {
      const ChainMapping m = match_chains(full, part);
      std::vector<std::string> used;
      for (const ChainPair& p : m.pairs) {
        EXPECT_EQ(chain_name(full, p.source_chain), chain_name(part, p.target_chain));
        used.push_back(chain_name(full, p.source_chain));
      }
      for (const std::string& d : c.drop) EXPECT_EQ(std::count(used.begin(), used.end(), d), 0) << d;
    }
    // Fewer source chains: exactly the dropped target chains stay unmatched.
    {
      const ChainMapping m = match_chains(part, full);
      for (const ChainPair& p : m.pairs) {
        const std::string t = chain_name(full, p.target_chain);
        const bool dropped = std::find(c.drop.begin(), c.drop.end(), t) != c.drop.end();
        EXPECT_EQ(chain_name(part, p.source_chain), dropped ? "-" : t);
      }
    }
  }
}

// ---- docs/method.md §3 on the real pairs, no hand mapping ----

struct BodyLabels {
  const char* file;
  const char* reference;
  const char* root;
  const char* spine;
  const char* neck;
  const char* left_arm;
  const char* right_arm;
  const char* left_leg;
  const char* right_leg;

  std::vector<std::pair<std::string, std::string>> parts() const {
    return {{"root", root},         {"spine", spine},         {"neck", neck},          {"left_arm", left_arm},
            {"right_arm", right_arm}, {"left_leg", left_leg}, {"right_leg", right_leg}};
  }
};

const BodyLabels kCmuBody{"cmu_01_01.bvh", nullptr, "Hips", "LowerBack", "Neck", "LeftShoulder", "RightShoulder", "LHipJoint", "RHipJoint"};
const BodyLabels kCesiumBody{"cesiumman/CesiumMan.gltf", nullptr, "Skeleton_torso_joint_1", "Skeleton_torso_joint_2",
                         "Skeleton_neck_joint_1", "Skeleton_arm_joint_L__4_", "Skeleton_arm_joint_R", "leg_joint_L_1",
                         "leg_joint_R_1"};
const BodyLabels kRigifyBody{"rigify_human.glb", nullptr, "spine", "spine.001", "spine.004", "shoulder.L", "shoulder.R", "thigh.L", "thigh.R"};
const BodyLabels kRigifyBasicBody{"rigify_basic_human_tpose_cm.glb", nullptr, "spine", "spine.001", "spine.004", "shoulder.L",
                              "shoulder.R", "thigh.L", "thigh.R"};
const BodyLabels kRobotBody{"RobotExpressive.glb", nullptr, "Bone", "Hips", "Neck", "Shoulder.L", "Shoulder.R", "UpperLeg.L", "UpperLeg.R"};
const BodyLabels kMannequinBody{kMannequin, nullptr, "root", "spine", "head", "upperarm.l", "upperarm.r", "upperleg.l", "upperleg.r"};
const BodyLabels kKayKitBody{kKayKitAnim, kMannequin, "root", "spine", "head", "upperarm.l", "upperarm.r", "upperleg.l", "upperleg.r"};

const BodyLabels* const kLabelled[] = {&kCmuBody, &kCesiumBody, &kRigifyBody, &kRigifyBasicBody, &kRobotBody, &kMannequinBody, &kKayKitBody};

struct RealPair {
  const BodyLabels* source;
  const BodyLabels* target;
};
const RealPair kRealPairs[] = {
    {&kCmuBody, &kCesiumBody}, {&kCmuBody, &kRigifyBody},     {&kCmuBody, &kRigifyBasicBody}, {&kCmuBody, &kRobotBody},
    {&kCmuBody, &kMannequinBody}, {&kKayKitBody, &kCesiumBody}, {&kKayKitBody, &kRobotBody},
};

// The anatomy of every chain: its body label, or for an unlabelled chain the label of the nearest
// labelled chain above it plus "+" (fingers: "left_arm+", toes and heels: "left_leg+", breasts:
// "spine+", rigify's pelvis side bones: "root+").
std::vector<std::string> anatomy(const Rig& rig, const BodyLabels& labels) {
  const auto& chains = rig.armature.chains;
  std::vector<std::string> out(chains.size());
  for (const auto& [part, name] : labels.parts()) {
    const int c = rig.armature.find_chain(name);
    EXPECT_GE(c, 0) << labels.file << ": no chain " << name;
    if (c >= 0) out[c] = part;
  }
  for (size_t c = 0; c < chains.size(); ++c)  // hierarchy order: parents are labelled first
    if (out[c].empty()) {
      const std::string& above = out[chains[c].parent_chain];
      out[c] = above.back() == '+' ? above : above + "+";
    }
  return out;
}

int nodes(const Rig& rig, int chain) { return static_cast<int>(rig.armature.chains[chain].nodes().size()); }

TEST(MatchChains, LabelsAgreeWithTheGeometry) {
  // Canonical left is +X: every left-labelled chain lies at +X, every right one at -X (CesiumMan's
  // arms are numbered in opposite directions, its names still tell the truth).
  for (const BodyLabels* l : kLabelled) {
    SCOPED_TRACE(l->file);
    const Loaded r = load_rig(l->file, l->reference);
    for (const char* left : {l->left_arm, l->left_leg})
      EXPECT_GT(chain_features(r.rig, r.rig.armature.find_chain(left)).median.x, 0.03f) << left;
    for (const char* right : {l->right_arm, l->right_leg})
      EXPECT_LT(chain_features(r.rig, r.rig.armature.find_chain(right)).median.x, -0.03f) << right;
    for (const char* arm : {l->left_arm, l->right_arm})
      EXPECT_GT(chain_features(r.rig, r.rig.armature.find_chain(arm)).median.y, 0.5f) << arm;
    for (const char* leg : {l->left_leg, l->right_leg})
      EXPECT_LT(chain_features(r.rig, r.rig.armature.find_chain(leg)).median.y, 0.5f) << leg;
  }
}

TEST(MatchChains, RealPairsMatchTheirTrueCounterparts) {
  float min_body = 1e9f, min_body_multi = 1e9f, max_wrong = -1e9f;
  std::string min_body_what, min_body_multi_what, max_wrong_what = "(none)";
  std::printf("%-28s %-34s %-26s %-26s %7s %7s\n", "pair", "part", "target chain", "source chain", "score", "conf");
  for (const RealPair& pair : kRealPairs) {
    const std::string label = std::string(pair.source->file).substr(0, 12) + " -> " + std::string(pair.target->file).substr(0, 12);
    SCOPED_TRACE(label);
    const Loaded s = load_rig(pair.source->file, pair.source->reference);
    const Loaded t = load_rig(pair.target->file, pair.target->reference);
    const ChainMapping m = match_chains(s.rig, t.rig);
    const std::vector<std::string> sa = anatomy(s.rig, *pair.source), ta = anatomy(t.rig, *pair.target);
    const auto source_parts = pair.source->parts(), target_parts = pair.target->parts();
    for (size_t k = 0; k < source_parts.size(); ++k) {
      const auto& [part, target_name] = target_parts[k];
      const std::string& source_name = source_parts[k].second;
      const int tc = t.rig.armature.find_chain(target_name);
      ASSERT_GE(tc, 0) << target_name;
      const ChainPair& p = m.pairs[tc];
      EXPECT_EQ(chain_name(s.rig, p.source_chain), source_name) << part << ": " << target_name;
      std::printf("%-28s %-34s %-26s %-26s %7.3f %7.3f\n", label.c_str(), part.c_str(), target_name.c_str(),
                  chain_name(s.rig, p.source_chain).c_str(), p.score, p.confidence);
      if (p.source_chain < 0) continue;
      const std::string what = label + " " + part;
      // A one-joint chain has no direction (docs/method.md §2), so with unit weights it scores at most 3:
      // the score and confidence bounds apply to pairs of real chains.
      const bool multi = nodes(s.rig, p.source_chain) > 1 && nodes(t.rig, tc) > 1;
      if (multi) {
        EXPECT_GE(p.score, 3.0f) << part;
        EXPECT_GT(p.confidence, 0.0f) << part;
        if (p.score < min_body_multi) min_body_multi = p.score, min_body_multi_what = what;
      }
      if (tc != 0 && p.score < min_body) min_body = p.score, min_body_what = what;  // the root pair is forced
    }
    // Every other matched pair: print it, and keep the best-scoring one whose anatomy differs.
    for (const ChainPair& p : m.pairs) {
      if (p.source_chain < 0) continue;
      const std::string& tpart = ta[p.target_chain];
      const std::string& spart = sa[p.source_chain];
      if (tpart.back() == '+' || spart.back() == '+')
        std::printf("%-28s %-34s %-26s %-26s %7.3f %7.3f%s\n", label.c_str(), (spart + " -> " + tpart).c_str(),
                    chain_name(t.rig, p.target_chain).c_str(), chain_name(s.rig, p.source_chain).c_str(), p.score, p.confidence,
                    tpart == spart ? "" : "  WRONG");
      if (tpart != spart && p.score > max_wrong)
        max_wrong = p.score, max_wrong_what = label + " " + chain_name(s.rig, p.source_chain) + " -> " + chain_name(t.rig, p.target_chain);
    }
    // Fingers on one side only: every finger chain of the target stays unmatched.
    const bool source_has_fingers = std::count(sa.begin(), sa.end(), "left_arm+") > 0;
    if (!source_has_fingers) {
      for (size_t c = 0; c < ta.size(); ++c) {
        if (ta[c] == "left_arm+" || ta[c] == "right_arm+") {
          EXPECT_EQ(m.source_of(static_cast<int>(c)), -1) << chain_name(t.rig, static_cast<int>(c));
        }
      }
    }
  }
  std::printf("lowest body pair (root excluded): %.3f (%s)\n", min_body, min_body_what.c_str());
  std::printf("lowest body pair of multi-joint chains: %.3f (%s)\n", min_body_multi, min_body_multi_what.c_str());
  std::printf("highest pair across different anatomy: %.3f (%s)\n", max_wrong, max_wrong_what.c_str());
}

TEST(MatchChains, EveryOrderedPairOfTheHumansMatchesTheirBodies) {
  // Beyond the pairs above: all 42 ordered pairs of the seven labelled humans.
  std::vector<Loaded> rigs;
  for (const BodyLabels* l : kLabelled) rigs.push_back(load_rig(l->file, l->reference));
  for (size_t i = 0; i < rigs.size(); ++i)
    for (size_t j = 0; j < rigs.size(); ++j) {
      if (i == j) continue;
      SCOPED_TRACE(std::string(kLabelled[i]->file) + " -> " + kLabelled[j]->file);
      const ChainMapping m = match_chains(rigs[i].rig, rigs[j].rig);
      const auto source_parts = kLabelled[i]->parts(), target_parts = kLabelled[j]->parts();
      for (size_t k = 0; k < target_parts.size(); ++k) {
        const int tc = rigs[j].rig.armature.find_chain(target_parts[k].second);
        EXPECT_EQ(chain_name(rigs[i].rig, m.source_of(tc)), source_parts[k].second) << target_parts[k].first;
      }
    }
}

// ---- Invariance (docs/method.md §1, §7.4) ----

struct SourceVariant {
  std::string what;
  Character character;
  CanonicalOptions canonical;
  std::vector<int> old_of_new;  // empty: joints unchanged
  bool axis_aligned = true;     // turned by a multiple of 90 degrees (or not turned)
};

std::vector<SourceVariant> variants_of(const Character& ch) {
  using testing::rotation_about;
  std::vector<SourceVariant> out;
  for (float degrees : {90.0f, 180.0f, -90.0f, 30.0f, -135.0f}) {
    const bool aligned = static_cast<int>(degrees) % 90 == 0;
    out.push_back({"turned " + std::to_string(static_cast<int>(degrees)) + " degrees about up",
                   testing::with_world_transform(ch, rotation_about({0, 1, 0}, degrees)), {}, {}, aligned});
  }
  CanonicalOptions z_up;
  z_up.up = glm::vec3(0, 0, 1);
  out.push_back({"Z-up", testing::with_world_transform(ch, testing::y_up_to_z_up()), z_up, {}});
  out.push_back({"scaled x100", testing::with_world_transform(ch, testing::uniform_scale(100.0f)), {}, {}});
  testing::Relabelled r = testing::renamed_and_reordered(ch);
  out.push_back({"renamed and reordered", std::move(r.character), {}, r.old_of_new});
  // All at once.
  testing::Relabelled all = testing::renamed_and_reordered(ch, "bone_");
  out.push_back({"renamed, reordered, Z-up, x0.01, turned 90",
                 testing::with_world_transform(all.character, testing::y_up_to_z_up() * testing::uniform_scale(0.01f) *
                                                                 rotation_about({0, 1, 0}, 90.0f)),
                 z_up, all.old_of_new});
  return out;
}

// With `geometry_only`, the name term is off: renaming cannot change anything. With the default
// weights the name term (0.1) may break near-ties differently once the names are gone, so for
// renamed sources only the labelled body chains must agree (docs/method.md §3: geometry decides).
void expect_same_mappings(const char* target_file, const BodyLabels& target_labels, bool geometry_only) {
  const Character cmu = load_or_fail("cmu_01_01.bvh");
  MatchWeights w;
  if (geometry_only) w.name = 0.0f;
  const Rig base_source = make_rig(cmu).take();
  const Character target = load_or_fail(target_file);
  const Rig t = make_rig(target).take();
  const ChainMapping base = match_chains(base_source, t, w);
  const std::vector<int> expected = mapping_by_joint(base, base_source);
  std::vector<bool> body(expected.size(), false);
  for (const auto& [part, name] : target_labels.parts()) body[t.armature.find_chain(name)] = true;
  for (const SourceVariant& v : variants_of(cmu)) {
    SCOPED_TRACE(v.what);
    const Rig s = make_rig(v.character, {}, v.canonical).take();
    ASSERT_EQ(s.armature.chains.size(), base_source.armature.chains.size());
    const ChainMapping m = match_chains(s, t, w);
    const std::vector<int> got = mapping_by_joint(m, s, v.old_of_new);
    const bool renamed = !v.old_of_new.empty();
    for (size_t c = 0; c < expected.size(); ++c) {
      const std::string msg = t.armature.chains[c].name + " <- " + (got[c] < 0 ? "-" : cmu.skeleton.names[got[c]]) +
                              ", expected " + (expected[c] < 0 ? "-" : cmu.skeleton.names[expected[c]]);
      if (renamed && !geometry_only && !body[c]) {
        if (got[c] != expected[c]) std::printf("  %s, %s: %s (name term)\n", target_file, v.what.c_str(), msg.c_str());
        continue;
      }
      EXPECT_EQ(got[c], expected[c]) << msg;
      if (got[c] != expected[c] || got[c] < 0 || (renamed && !geometry_only)) continue;
      // The geometric score is the same; off-axis turns skip the 15-degree snap the unturned
      // source gets (CMU's mirror axis is 0.22 degrees off +X), so they agree less closely.
      EXPECT_NEAR(m.pairs[c].score, base.pairs[c].score, v.axis_aligned ? 1e-4f : 5e-3f) << t.armature.chains[c].name;
    }
  }
}

TEST(MatchInvariance, CmuOntoRigifyDoesNotDependOnAxesUnitsNamesOrOrder) {
  expect_same_mappings("rigify_human.glb", kRigifyBody, true);
  expect_same_mappings("rigify_human.glb", kRigifyBody, false);
}

TEST(MatchInvariance, CmuOntoRobotDoesNotDependOnAxesUnitsNamesOrOrder) {
  expect_same_mappings("RobotExpressive.glb", kRobotBody, true);
  expect_same_mappings("RobotExpressive.glb", kRobotBody, false);
}

// Known failure (reported): canonical_frame snaps left/forward to a world axis within 15 degrees,
// so a source turned by less than that is snapped back onto the world axes and its canonical frame
// is off by the whole turn. cmu turned 10 degrees gets another finger mapping on rigify_human
// (palm.02.L loses LeftFingerBase to palm.04.L) and scores off by up to 0.15. docs/method.md §1 asks for
// invariance at any angle; enable once the snap no longer undoes small turns.
TEST(MatchInvariance, SmallTurnsAreNotSnappedAway) {
  const Character cmu = load_or_fail("cmu_01_01.bvh");
  const Rig base = make_rig(cmu).take();
  for (float degrees : {5.0f, 10.0f, 14.0f}) {
    SCOPED_TRACE(degrees);
    const glm::mat4 turn = testing::rotation_about({0, 1, 0}, degrees);
    const Character turned = testing::with_world_transform(cmu, turn);
    const Rig s = make_rig(turned).take();
    const glm::vec3 facing = glm::vec3(turn * glm::vec4(base.frame.forward, 0.0f));
    EXPECT_GT(glm::dot(s.frame.forward, facing), std::cos(glm::radians(0.5f)));
    for (const char* target_file : {"rigify_human.glb", "RobotExpressive.glb"}) {
      const Character target = load_or_fail(target_file);
      const Rig t = make_rig(target).take();
      EXPECT_EQ(mapping_by_joint(match_chains(s, t), s), mapping_by_joint(match_chains(base, t), base)) << target_file;
    }
  }
}

TEST(MatchInvariance, FoxOntoItselfAndOntoARenamedCopy) {
  const Character fox = load_or_fail("Fox.glb");
  const Rig rig = make_rig(fox).take();
  const ChainMapping self = match_chains(rig, rig);
  for (size_t c = 0; c < self.pairs.size(); ++c) EXPECT_EQ(self.source_of(static_cast<int>(c)), static_cast<int>(c));

  const testing::Relabelled copy = testing::renamed_and_reordered(fox);
  const Rig renamed = make_rig(copy.character).take();
  ASSERT_EQ(renamed.armature.chains.size(), rig.armature.chains.size());
  for (const auto& [source, target, source_map, target_map] :
       {std::tuple{&rig, &renamed, std::vector<int>{}, copy.old_of_new}, std::tuple{&renamed, &rig, copy.old_of_new, std::vector<int>{}}}) {
    const ChainMapping m = match_chains(*source, *target);
    for (const ChainPair& p : m.pairs) {
      ASSERT_GE(p.source_chain, 0) << target->armature.chains[p.target_chain].name;
      auto original = [](const Rig& r, int chain, const std::vector<int>& map) {
        const int j = r.armature.chains[chain].joints[0];
        return map.empty() ? j : map[j];
      };
      EXPECT_EQ(original(*source, p.source_chain, source_map), original(*target, p.target_chain, target_map))
          << fox.skeleton.names[original(*target, p.target_chain, target_map)];
    }
  }
}

// ---- The mapping file (docs/method.md §3) ----

std::string error_text(const Result<ChainMapping>& r) { return r.ok() ? "(no error)" : r.error().what(); }

TEST(MappingFile, WriteThenReadGivesTheSamePairs) {
  testing::TempDir dir;
  const Loaded s = load_rig("cmu_01_01.bvh"), t = load_rig("RobotExpressive.glb");
  const ChainMapping m = match_chains(s.rig, t.rig);
  const std::string path = dir.file("mapping.json");
  ASSERT_TRUE(io::write_mapping(path, "cmu_01_01.bvh", s.rig, "RobotExpressive.glb", t.rig, m).ok());
  Rig rs = s.rig, rt = t.rig;
  const Result<ChainMapping> back = io::read_mapping(path, rs, rt);
  ASSERT_TRUE(back.ok()) << back.error().what();
  ASSERT_EQ(back.value().pairs.size(), m.pairs.size());
  for (size_t k = 0; k < m.pairs.size(); ++k) {
    EXPECT_EQ(back.value().pairs[k].target_chain, m.pairs[k].target_chain);
    EXPECT_EQ(back.value().pairs[k].source_chain, m.pairs[k].source_chain);
    EXPECT_NEAR(back.value().pairs[k].score, m.pairs[k].score, 1e-5f);
    EXPECT_NEAR(back.value().pairs[k].confidence, m.pairs[k].confidence, 1e-5f);
  }
  // The chains came back as they were, virtual ends included.
  EXPECT_EQ(testing::chain_specs(*rt.skeleton, rt.armature), testing::chain_specs(*t.rig.skeleton, t.rig.armature));
  EXPECT_EQ(testing::chain_specs(*rs.skeleton, rs.armature), testing::chain_specs(*s.rig.skeleton, s.rig.armature));
  for (size_t c = 0; c < rt.armature.chains.size(); ++c) {
    EXPECT_EQ(rt.armature.chains[c].virtual_end, t.rig.armature.chains[c].virtual_end);
    EXPECT_EQ(rt.armature.chains[c].parent_chain, t.rig.armature.chains[c].parent_chain);
    EXPECT_NEAR(rt.armature.chains[c].length, t.rig.armature.chains[c].length, 1e-6f);
  }
  EXPECT_EQ(rt.armature.pelvis, t.rig.armature.pelvis);
}

struct MappingFixture {
  testing::TempDir dir;
  Loaded s = load_rig("cmu_01_01.bvh");
  Loaded t = load_rig("cesiumman/CesiumMan.gltf");
  nlohmann::json doc;
  std::string path = dir.file("edited.json");

  MappingFixture() { doc = nlohmann::json::parse(io::mapping_to_json("cmu_01_01.bvh", s.rig, "CesiumMan.gltf", t.rig, match_chains(s.rig, t.rig))); }
  nlohmann::json& pair_of(const std::string& target_chain) {
    for (auto& p : doc["pairs"])
      if (p["target_chain"] == target_chain) return p;
    ADD_FAILURE() << "no pair for " << target_chain;
    return doc["pairs"][0];
  }
  Result<ChainMapping> read() {
    std::ofstream(path) << doc.dump(2);
    Rig rs = s.rig, rt = t.rig;
    return io::read_mapping(path, rs, rt);
  }
};

TEST(MappingFile, HandEditedMappingIsUsedAsIs) {
  MappingFixture f;
  // Swap the arms, unmatch the neck.
  f.pair_of("Skeleton_arm_joint_L__4_")["source_chain"] = "RightShoulder";
  f.pair_of("Skeleton_arm_joint_R")["source_chain"] = "LeftShoulder";
  f.pair_of("Skeleton_neck_joint_1")["source_chain"] = nullptr;
  const Result<ChainMapping> r = f.read();
  ASSERT_TRUE(r.ok()) << r.error().what();
  const Rig& s = f.s.rig;
  const Rig& t = f.t.rig;
  std::map<std::string, std::string> got;
  for (const ChainPair& p : r.value().pairs) got[chain_name(t, p.target_chain)] = chain_name(s, p.source_chain);
  EXPECT_EQ(got, (std::map<std::string, std::string>{{"Skeleton_torso_joint_1", "Hips"},
                                                     {"Skeleton_torso_joint_2", "LowerBack"},
                                                     {"Skeleton_neck_joint_1", "-"},
                                                     {"Skeleton_arm_joint_L__4_", "RightShoulder"},
                                                     {"Skeleton_arm_joint_R", "LeftShoulder"},
                                                     {"leg_joint_L_1", "LHipJoint"},
                                                     {"leg_joint_R_1", "RHipJoint"}}));

  // Hand-edited chains are used as is too: the neck chain cut to one joint, renamed.
  f.doc["chains"]["target"][2] = {{"name", "neck"}, {"joints", {"Skeleton_neck_joint_1"}}};
  f.pair_of("Skeleton_neck_joint_1")["target_chain"] = "neck";
  f.pair_of("neck")["source_chain"] = "Neck";
  Rig rs = f.s.rig, rt = f.t.rig;
  std::ofstream(f.path) << f.doc.dump(2);
  const Result<ChainMapping> r2 = io::read_mapping(f.path, rs, rt);
  ASSERT_TRUE(r2.ok()) << r2.error().what();
  const int neck = rt.armature.find_chain("neck");
  ASSERT_GE(neck, 0);
  EXPECT_EQ(rt.armature.chains[neck].joints, std::vector<int>{rt.skeleton->find("Skeleton_neck_joint_1")});
  EXPECT_EQ(chain_name(rs, r2.value().source_of(neck)), "Neck");
}

TEST(MappingFile, BadNamesAreErrorsNamingTheFileAndTheName) {
  auto expect_error = [](MappingFixture& f, const std::string& needle) {
    const std::string msg = error_text(f.read());
    EXPECT_EQ(msg.rfind(f.path, 0), 0u) << msg;
    EXPECT_NE(msg.find(needle), std::string::npos) << msg;
  };
  {
    MappingFixture f;
    f.pair_of("leg_joint_L_1")["source_chain"] = "NoSuchSourceChain";
    expect_error(f, "'NoSuchSourceChain'");
  }
  {
    MappingFixture f;
    f.pair_of("leg_joint_L_1")["target_chain"] = "NoSuchTargetChain";
    expect_error(f, "'NoSuchTargetChain'");
  }
  {
    MappingFixture f;
    f.pair_of("leg_joint_R_1")["source_chain"] = "LHipJoint";
    expect_error(f, "'LHipJoint'");
    expect_error(f, "twice");
  }
  {
    MappingFixture f;
    f.doc["chains"]["source"][1]["joints"][2] = "NoSuchSourceJoint";
    expect_error(f, "'NoSuchSourceJoint'");
  }
  {
    MappingFixture f;
    f.doc["chains"]["target"][3]["joints"][0] = "NoSuchTargetJoint";
    expect_error(f, "'NoSuchTargetJoint'");
  }
  {
    MappingFixture f;
    f.doc["chains"]["target"][1]["virtual_end"] = "NoSuchVirtualEnd";
    expect_error(f, "'NoSuchVirtualEnd'");
  }
  {
    MappingFixture f;
    f.doc["pairs"][0]["colour"] = "blue";
    expect_error(f, "'colour'");
  }
}

// ---- Names and weights ----

TEST(NameSimilarity, SidesAndTokens) {
  EXPECT_GT(name_similarity("LeftArm", "arm.L"), 0.0f);
  EXPECT_FLOAT_EQ(name_similarity("LeftArm", "Arm_L"), 1.0f);
  EXPECT_GT(name_similarity("LeftUpLeg", "up_leg.l"), 0.0f);
  EXPECT_GT(name_similarity("mixamorig:LeftHand", "hand_l"), 0.0f);
  EXPECT_FLOAT_EQ(name_similarity("LeftArm", "upperarm.r"), -1.0f);
  EXPECT_FLOAT_EQ(name_similarity("LHipJoint", "RightUpLeg"), -1.0f);
  EXPECT_FLOAT_EQ(name_similarity("Shoulder.L", "shoulder.R"), -1.0f);
  EXPECT_FLOAT_EQ(name_similarity("spine.001", "Spine.001"), 1.0f);
  EXPECT_FLOAT_EQ(name_similarity("Hips", "Neck"), 0.0f);
  EXPECT_FLOAT_EQ(name_similarity("j17", "Hips"), 0.0f);
  for (const char* a : {"LeftArm", "upperarm.l", "Skeleton_arm_joint_R__2_", "x"})
    for (const char* b : {"LeftArm", "upperarm.l", "Skeleton_arm_joint_R__2_", "x"}) {
      const float s = name_similarity(a, b);
      EXPECT_GE(s, -1.0f);
      EXPECT_LE(s, 1.0f);
      EXPECT_FLOAT_EQ(s, name_similarity(b, a)) << a << " / " << b;
    }
}

// Known failure (reported): an all-lower-case compound ("upperarm", "upleg") is one token, so it
// shares nothing with "Arm" or "Leg" and the Jaccard overlap is 0. Enable once tokens match by
// containment (or compounds are split).
TEST(NameSimilarity, CompoundNamesShareATokenPart) {
  EXPECT_GT(name_similarity("LeftArm", "upperarm.l"), 0.0f);
  EXPECT_GT(name_similarity("LeftUpLeg", "upleg.l"), 0.0f);
  EXPECT_GT(name_similarity("UpperLeg.L", "upperleg.l"), 0.0f);
  EXPECT_FLOAT_EQ(name_similarity("LeftArm", "upperarm.r"), -1.0f);
}

TEST(ParseWeights, ParsesAndRejectsJunk) {
  const MatchWeights w = parse_weights("root=2,end=0.5,dir=1.5,median=0,name=0.25,min=2.5").take();
  EXPECT_FLOAT_EQ(w.root, 2.0f);
  EXPECT_FLOAT_EQ(w.end, 0.5f);
  EXPECT_FLOAT_EQ(w.dir, 1.5f);
  EXPECT_FLOAT_EQ(w.median, 0.0f);
  EXPECT_FLOAT_EQ(w.name, 0.25f);
  EXPECT_FLOAT_EQ(w.min_score, 2.5f);
  const MatchWeights some = parse_weights("min_score=3").take();
  EXPECT_FLOAT_EQ(some.min_score, 3.0f);
  EXPECT_FLOAT_EQ(some.root, MatchWeights{}.root);
  EXPECT_FLOAT_EQ(some.name, MatchWeights{}.name);
  const MatchWeights empty = parse_weights("").take();
  EXPECT_FLOAT_EQ(empty.min_score, MatchWeights{}.min_score);
  for (const char* junk : {"root", "root=", "root=abc", "root=1x", "root=nan", "root=inf", "elbow=1", "=1", "root=1;end=2"}) {
    bool threw = false;
    try {
      parse_weights(junk).take();
    } catch (const Error& e) {
      threw = true;
      EXPECT_NE(std::string(e.what()).find("--weights"), std::string::npos) << e.what();
    }
    EXPECT_TRUE(threw) << junk;
  }
}

TEST(ChainScore, WeightsScaleTheTerms) {
  const Loaded l = load_rig("cmu_01_01.bvh");
  const int arm = l.rig.armature.find_chain("LeftShoulder");
  MatchWeights w;
  w.name = 0.0f;
  // Against itself every distance is 0 and the direction cosine 1: root + end + dir + median + length.
  EXPECT_NEAR(chain_score(l.rig, arm, l.rig, arm, w), 4.5f, 1e-5f);
  w.root = 2.0f;
  w.dir = 0.5f;
  EXPECT_NEAR(chain_score(l.rig, arm, l.rig, arm, w), 5.0f, 1e-5f);
  // A one-joint chain has no direction: the direction term is 0.
  const int thumb = l.rig.armature.find_chain("LThumb");
  EXPECT_EQ(chain_features(l.rig, thumb).dir, glm::vec3(0.0f));
  MatchWeights unnamed;
  unnamed.name = 0.0f;
  EXPECT_NEAR(chain_score(l.rig, thumb, l.rig, thumb, unnamed), 3.5f, 1e-5f);
  // The name term adds w.name x similarity.
  MatchWeights named;
  named.name = 1.0f;
  EXPECT_NEAR(chain_score(l.rig, arm, l.rig, arm, named), 5.5f, 1e-5f);
  // The length term: w / (1 + |L_s - L_t|), canonical lengths in heights (the arm against the thumb).
  MatchWeights length_only;
  length_only.root = length_only.end = length_only.dir = length_only.median = length_only.name = 0.0f;
  length_only.length = 2.0f;
  const float la = chain_features(l.rig, arm).length, lt = chain_features(l.rig, thumb).length;
  EXPECT_GT(la, 0.4f);  // clavicle, upper arm and forearm of a 1-height character
  EXPECT_NEAR(chain_score(l.rig, arm, l.rig, thumb, length_only), 2.0f / (1.0f + std::abs(la - lt)), 1e-5f);
}

}  // namespace
}  // namespace chainshift
