// The matching-weights study (docs/method.md §3): for candidate weight sets, on every real pair and on
// every ordered pair of bundled humans, how many labelled body chains are matched to their true
// counterpart, the weakest true pair's score and confidence, how many spurious pairs survive
// min_score (a labelled chain matched to a wrong chain, or an unlabelled target chain taking a
// labelled source body chain: a stolen limb), and how many extra pairs between unlabelled chains
// (fingers, thumbs, breasts) survive: some are right (thumb to thumb), some not (breast to thumb).
//   weights_study DATA_DIR [--list]
#include <cstdio>
#include <fstream>
#include <map>
#include <string>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "chainshift/matching.h"

using namespace chainshift;

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: weights_study DATA_DIR\n");
    return 2;
  }
  const std::string dir = argv[1];
  const bool list = argc > 2 && std::string(argv[2]) == "--list";  // name every spurious pair
  std::ifstream in(dir + "/chain_labels.json");
  const nlohmann::json labels = nlohmann::json::parse(in);
  const std::string kaykit_anim = "KayKit_Rig_Medium_MovementBasic.glb", mannequin = "kaykit_mannequin/manny_med_mod.gltf";
  // Pairs within each group: the seven humans and the five quadrupeds. No hint files (KayKit's clip
  // file is matched without its mannequin as a reference, as a user runs it).
  const std::vector<std::vector<std::string>> groups = {
      {"cmu_01_01.bvh", "cesiumman/CesiumMan.gltf", "rigify_human.glb", "rigify_basic_human_tpose_cm.glb", "RobotExpressive.glb", mannequin,
       kaykit_anim},
      {"Fox.glb", "quaternius/Wolf.glb", "quaternius/Horse.glb", "quaternius/Stag.glb", "quaternius/Apatosaurus.glb"}};
  std::map<std::string, Character> chars;
  std::map<std::string, Rig> rigs;
  for (const auto& group : groups)
    for (const auto& f : group) {
      chars[f] = io::load_character(dir + "/" + f).take();
      rigs[f] = make_rig(chars[f]).take();
    }
  struct Candidate {
    const char* name;
    MatchWeights w;
  };
  auto mk = [](float r, float e, float d, float m, float n, float min, float length = 0.0f) {
    MatchWeights w;
    w.root = r, w.end = e, w.dir = d, w.median = m, w.name = n, w.min_score = min, w.length = length;
    return w;
  };
  const std::vector<Candidate> candidates = {
      {"all 1, name 0, min 2.0", mk(1, 1, 1, 1, 0, 2.0f)},    {"all 1, name 0.1, min 2.0", mk(1, 1, 1, 1, 0.1f, 2.0f)},
      {"all 1, name 0, min 2.2", mk(1, 1, 1, 1, 0, 2.2f)}, {"all 1, name 0.1, min 2.7", mk(1, 1, 1, 1, 0.1f, 2.7f)},
      {"dir 2, min 3.0", mk(1, 1, 2, 1, 0.1f, 3.0f)},          {"root 2 end 2, min 3.5", mk(2, 2, 1, 1, 0.1f, 3.5f)},
      {"median 0, min 1.7", mk(1, 1, 1, 0, 0.1f, 1.7f)},       {"dir 0, min 1.7", mk(1, 1, 0, 1, 0.1f, 1.7f)},
      {"length 1, min 2.2", mk(1, 1, 1, 1, 0, 2.2f, 1)},      {"length 1, min 3.0", mk(1, 1, 1, 1, 0, 3.0f, 1)},
      {"length 1, min 2.7", mk(1, 1, 1, 1, 0, 2.7f, 1)},      {"length 1, min 2.9", mk(1, 1, 1, 1, 0, 2.9f, 1)},
      {"length 1, min 3.2", mk(1, 1, 1, 1, 0, 3.2f, 1)},      {"length 2, min 4.0", mk(1, 1, 1, 1, 0, 4.0f, 2)},
      {"length 0.5, min 2.45", mk(1, 1, 1, 1, 0, 2.45f, 0.5f)}, {"length 0.5, min 2.6 *", mk(1, 1, 1, 1, 0, 2.6f, 0.5f)},
      {"length 0.3, min 2.35", mk(1, 1, 1, 1, 0, 2.35f, 0.3f)},
  };
  std::printf("%-26s %8s %10s %10s %9s %7s\n", "weights", "correct", "min score", "min conf", "spurious", "extra");
  for (const Candidate& c : candidates) {
    int correct = 0, total = 0, spurious = 0, extra = 0;
    float min_score = 1e9f, min_conf = 1e9f;
    for (const auto& group : groups)
      for (const auto& s : group)
      for (const auto& t : group) {
        if (s == t) continue;
        const Rig& rs = rigs[s];
        const Rig& rt = rigs[t];
        const ChainMapping m = match_chains(rs, rt, c.w);
        std::map<std::string, std::string> true_source;  // target chain -> source chain
        for (const auto& [part, tname] : labels.at(t).items())
          if (part[0] != '_' && labels.at(s).contains(part)) true_source[tname.get<std::string>()] = labels.at(s).at(part).get<std::string>();
        for (const ChainPair& p : m.pairs) {
          const std::string& tname = rt.armature.chains[p.target_chain].name;
          const std::string sname = p.source_chain >= 0 ? rs.armature.chains[p.source_chain].name : "";
          auto it = true_source.find(tname);
          if (it != true_source.end()) {
            ++total;
            if (sname == it->second) {
              ++correct;
              min_score = std::min(min_score, p.score);
              if (p.target_chain != 0) min_conf = std::min(min_conf, p.confidence);
            } else if (sname.empty()) {
              if (list) std::printf("  missed: %s -> %s: %s (score %.3f)\n", s.c_str(), t.c_str(), tname.c_str(), p.score);
            } else {
              ++spurious;
              if (list) std::printf("  spurious: %s -> %s: %s took %s\n", s.c_str(), t.c_str(), tname.c_str(), sname.c_str());
            }
          } else if (!sname.empty()) {
            // An unlabelled target chain (finger, palm, breast, heel...) matched to a labelled
            // source body chain is a stolen limb; matched to an unlabelled one, a finger-like pair.
            bool source_is_body = false;
            for (const auto& [part, n] : labels.at(s).items()) source_is_body |= n.get<std::string>() == sname;
            if (source_is_body) ++spurious;
            else ++extra;
            if (source_is_body && list) std::printf("  stolen: %s -> %s: %s took %s\n", s.c_str(), t.c_str(), tname.c_str(), sname.c_str());
          }
        }
      }
    std::printf("%-26s %4d/%-4d %10.3f %10.3f %9d %7d\n", c.name, correct, total, min_score, min_conf, spurious, extra);
  }
  return 0;
}
