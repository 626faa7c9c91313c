// Matching on creatures (chains labelled by hand in tests/data/chain_labels.json): legs onto legs,
// front to front, hind to hind, left to left; the tail onto the tail, spine and neck onto spine or
// neck; and no extra
// chain (ears, a mane, a second tail) takes a labelled body chain of the other character.
#include <gtest/gtest.h>

#include <fstream>
#include <map>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "chainshift/matching.h"
#include "rig_transforms.h"

namespace chainshift {
namespace {

using testing::load_or_fail;

constexpr const char* kQuadrupeds[] = {"Fox.glb", "quaternius/Wolf.glb", "quaternius/Horse.glb", "quaternius/Stag.glb",
                                       "quaternius/Apatosaurus.glb"};

const nlohmann::json& labels() {
  static const nlohmann::json doc = [] {
    std::ifstream in(testing::data_path("chain_labels.json"));
    return nlohmann::json::parse(in);
  }();
  return doc;
}

TEST(CreatureMatching, LegsOntoLegsFrontToFrontLeftToLeftTailOntoTail) {
  std::map<std::string, Character> characters;
  std::map<std::string, Rig> rigs;
  for (const char* f : kQuadrupeds) {
    characters[f] = load_or_fail(f);
    rigs[f] = make_rig(characters[f]).take();
    for (const auto& [part, chain] : labels().at(f).items())
      EXPECT_GE(rigs[f].armature.find_chain(chain.get<std::string>()), 0) << f << ": no chain " << chain << " (" << part << ")";
  }
  int checked = 0;
  for (const char* s : kQuadrupeds)
    for (const char* t : kQuadrupeds) {
      if (std::string(s) == t) continue;
      SCOPED_TRACE(std::string(s) + " -> " + t);
      const Rig& rs = rigs[s];
      const Rig& rt = rigs[t];
      const ChainMapping m = match_chains(rs, rt);
      const nlohmann::json& ls = labels().at(s);
      const nlohmann::json& lt = labels().at(t);
      std::map<std::string, std::string> body_part_of_source;
      for (const auto& [part, chain] : ls.items()) body_part_of_source[chain.get<std::string>()] = part;
      int axial_matched = 0;
      for (const ChainPair& p : m.pairs) {
        const std::string target_chain = rt.armature.chains[p.target_chain].name;
        const std::string source_chain = p.source_chain >= 0 ? rs.armature.chains[p.source_chain].name : "";
        std::string part;
        for (const auto& [k, chain] : lt.items())
          if (chain.get<std::string>() == target_chain) part = k;
        const bool axial = part == "spine" || part == "neck";
        if (axial) {
          // Spine and neck chains split differently (the Apatosaurus has one chain for both, the
          // Wolf a short spine and a long neck): an axial chain takes an axial chain or nothing.
          if (!source_chain.empty()) {
            const auto it = body_part_of_source.find(source_chain);
            ASSERT_NE(it, body_part_of_source.end()) << part << " took unlabelled " << source_chain;
            EXPECT_TRUE(it->second == "spine" || it->second == "neck") << part << " took " << it->second;
            ++axial_matched;
          }
        } else if (!part.empty() && ls.contains(part)) {
          EXPECT_EQ(source_chain, ls.at(part).get<std::string>()) << part;
          ++checked;
        } else if (!source_chain.empty()) {
          // An unlabelled target chain (an ear) or one the source lacks must not steal a body chain.
          EXPECT_EQ(body_part_of_source.count(source_chain), 0u) << target_chain << " took " << source_chain;
        }
      }
      EXPECT_GE(axial_matched, 1);
    }
  EXPECT_EQ(checked, 20 * 6);  // root, tail and four legs on each of the 20 ordered pairs
}

// Every matched pair lies on one side: left with left, right with right, midline with midline, on
// characters that share no anatomy too (the spider's legs against a wolf's neck scored above min).
TEST(CreatureMatching, NoPairCrossesSides) {
  const char* files[] = {"quaternius/Spider.glb", "quaternius/Wolf.glb", "quaternius/Trex.glb", "quaternius/George.glb", "Fox.glb",
                         "cmu_01_01.bvh"};
  std::map<std::string, Character> characters;
  std::map<std::string, Rig> rigs;
  for (const char* f : files) characters[f] = load_or_fail(f), rigs[f] = make_rig(characters[f]).take();
  int pairs = 0;
  for (const char* s : files)
    for (const char* t : files) {
      if (std::string(s) == t) continue;
      const ChainMapping m = match_chains(rigs[s], rigs[t]);
      for (const ChainPair& p : m.pairs) {
        if (p.source_chain < 0 || p.target_chain == 0) continue;
        EXPECT_EQ(chain_side(rigs[s], p.source_chain), chain_side(rigs[t], p.target_chain))
            << s << " -> " << t << ": " << rigs[t].armature.chains[p.target_chain].name << " took "
            << rigs[s].armature.chains[p.source_chain].name;
        ++pairs;
      }
    }
  EXPECT_GT(pairs, 100);
}

}  // namespace
}  // namespace chainshift
