// The joint-pairing study (docs/method.md §4): limb-direction error per bundled pair and per limb segment,
// with IK off (imitation only, which is what the pairing decides) and on.
//   pairing_study DATA_DIR [--json]
#include <cstdio>
#include <fstream>
#include <string>

#include <nlohmann/json.hpp>

#include "chainshift/io.h"
#include "chainshift/metrics.h"
#include "chainshift/retarget.h"

using namespace chainshift;

namespace {

std::vector<SegmentLabel> labels_for(const nlohmann::json& all, const std::string& file) {
  std::vector<SegmentLabel> out;
  for (const auto& [name, pair] : all.at(file).items()) out.push_back({name, pair[0], pair[1]});
  return out;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: pairing_study DATA_DIR [--json]\n");
    return 2;
  }
  const std::string dir = argv[1];
  const bool json = argc > 2 && std::string(argv[2]) == "--json";
  std::ifstream in(dir + "/limb_segments.json");
  const nlohmann::json labels = nlohmann::json::parse(in);
  struct Pair {
    std::string source, clip, reference, target;
  };
  const std::vector<Pair> pairs = {
      {"cmu_01_01.bvh", "", "", "cesiumman/CesiumMan.gltf"},
      {"cmu_01_01.bvh", "", "", "rigify_human.glb"},
      {"cmu_01_01.bvh", "", "", "rigify_basic_human_tpose_cm.glb"},
      {"cmu_01_01.bvh", "", "", "RobotExpressive.glb"},
      {"cmu_01_01.bvh", "", "", "kaykit_mannequin/manny_med_mod.gltf"},
      {"KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", "", "cesiumman/CesiumMan.gltf"},
      {"KayKit_Rig_Medium_MovementBasic.glb", "Rig_Medium|Walking_A", "", "RobotExpressive.glb"},
  };
  nlohmann::json out = nlohmann::json::array();
  if (!json) std::printf("%-38s %-32s %14s %14s\n", "source (clip)", "target", "IK off mean/95", "IK auto mean/95");
  for (const Pair& p : pairs) {
    const Character s = io::load_character(dir + "/" + p.source).take();
    const Character t = io::load_character(dir + "/" + p.target).take();
    ArmatureOptions ao;
    Character ref;
    if (!p.reference.empty()) {
      ref = io::load_character(dir + "/" + p.reference).take();
      ao.reference = &ref.skeleton;
    }
    const Rig rs = make_rig(s, ao).take(), rt = make_rig(t).take();
    const ChainMapping m = match_chains(rs, rt);
    const Clip& clip = s.clips[s.find_clip(p.clip)];
    const DenseClip src = sample_dense(s.skeleton, clip);
    const auto sw = world_transforms(s.skeleton, src);
    nlohmann::json row = {{"source", p.source}, {"clip", clip.name}, {"target", p.target}};
    float figures[4];
    for (int ik = 0; ik < 2; ++ik) {
      RetargetSettings st;
      st.defaults.ik = ik == 1 ? IkMode::kAuto : IkMode::kOff;
      const RetargetPlan plan = compile_plan(rs, rt, m, st, &clip).take();
      const DenseClip dst = retarget_clip(plan, src).take();
      const auto tw = world_transforms(t.skeleton, dst);
      const DirectionReport r = limb_direction_errors(rs, sw, labels_for(labels, p.source), rt, tw, labels_for(labels, p.target), src.frames).take();
      figures[2 * ik] = r.mean_deg;
      figures[2 * ik + 1] = r.p95_deg;
      nlohmann::json segs = nlohmann::json::object();
      for (const auto& e : r.segments) segs[e.name] = {{"mean", e.mean_deg}, {"p95", e.p95_deg}, {"max", e.max_deg}};
      row[ik ? "ik_on" : "ik_off"] = {{"mean", r.mean_deg}, {"p95", r.p95_deg}, {"segments", segs}};
      if (!json) {
        for (const auto& e : r.segments)
          if (e.mean_deg > 2.0f || e.p95_deg > 10.0f) std::printf(ik ? "    (IK on)  %-12s mean %.2f p95 %.2f max %.2f\n" : "    (IK off) %-12s mean %.2f p95 %.2f max %.2f\n", e.name.c_str(), e.mean_deg, e.p95_deg, e.max_deg);
      }
    }
    if (!json)
      std::printf("%-38s %-32s %6.2f /%6.2f %6.2f /%6.2f\n", (p.source + (p.clip.empty() ? "" : " (" + p.clip.substr(p.clip.find('|') + 1) + ")")).c_str(),
                  p.target.c_str(), figures[0], figures[1], figures[2], figures[3]);
    out.push_back(row);
  }
  if (json) std::printf("%s\n", out.dump(2).c_str());
  return 0;
}
