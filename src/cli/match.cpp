// chainshift match SOURCE TARGET [-o mapping.json] [--json] [--weights ...] [rig options, see rig_options.h]
#include <cstdio>
#include <iostream>

#include "chainshift/io.h"
#include "commands.h"
#include "rig_options.h"

namespace chainshift::cli {

namespace {

struct MatchArgs {
  std::string source, target, output, weights;
  bool json = false;
  RigArgs source_rig, target_rig;
};

std::string joint_list(const Rig& rig, const Chain& c) {
  std::string out;
  for (int j : c.nodes()) out += (out.empty() ? "" : " ") + rig.skeleton->names[j];
  return out;
}

void run_match(const MatchArgs& a) {
  RunInputs inputs;
  inputs.add(a.source, "the source");
  inputs.add(a.target, "the target");
  a.source_rig.add_inputs(inputs, "-source");
  a.target_rig.add_inputs(inputs, "-target");
  if (!a.output.empty()) inputs.check_output(a.output, "the mapping");
  const Character source = io::load_character(a.source).take();
  const Character target = io::load_character(a.target).take();
  std::shared_ptr<Character> sref, tref;
  const Rig s = a.source_rig.build(source, sref);
  const Rig t = a.target_rig.build(target, tref);
  const MatchWeights w = parse_weights(a.weights).take();
  const ChainMapping m = match_chains(s, t, w);
  if (!a.output.empty()) io::write_mapping(a.output, a.source, s, a.target, t, m).take();
  if (a.json) {
    std::cout << io::mapping_to_json(a.source, s, a.target, t, m);
    return;
  }
  // Unmatched chains that a matched chain below them pairs through (bridged_chains).
  std::vector<int> bridged_into(m.pairs.size(), -1);
  for (const ChainPair& p : m.pairs)
    for (int u : bridged_chains(s, t, m, p.target_chain)) bridged_into[static_cast<size_t>(u)] = p.target_chain;
  std::printf("%-26s %-58s %-26s %6s %6s\n", "target chain", "joints", "source chain", "score", "conf");
  for (const ChainPair& p : m.pairs) {
    const Chain& tc = t.armature.chains[p.target_chain];
    std::string note = p.source_chain >= 0 && p.confidence < 0 ? "  (its best source went elsewhere)" : "";
    if (const int into = bridged_into[static_cast<size_t>(p.target_chain)]; into >= 0)
      note = "  (paired with " + t.armature.chains[static_cast<size_t>(into)].name + "'s source, as one chain)";
    std::printf("%-26s %-58s %-26s %6.3f %6.3f%s\n", tc.name.c_str(), joint_list(t, tc).c_str(),
                p.source_chain >= 0 ? s.armature.chains[p.source_chain].name.c_str() : "-", p.score,
                p.source_chain >= 0 ? p.confidence : 0.0f, note.c_str());
  }
  if (!a.output.empty()) std::printf("mapping written to %s\n", a.output.c_str());
}

}  // namespace

void register_match(CLI::App& app) {
  auto a = std::make_shared<MatchArgs>();
  CLI::App* sub = app.add_subcommand("match", "Match the chains of a source and a target character");
  add_input_options(sub);
  sub->add_option("source", a->source, "Source character or clip file")->required();
  sub->add_option("target", a->target, "Target character file")->required();
  sub->add_option("-o,--output", a->output, "Write the mapping JSON here");
  sub->add_flag("--json", a->json, "Print the mapping JSON on stdout");
  sub->add_option("--weights", a->weights, "root=..,end=..,dir=..,median=..,length=..,name=..,min=..")->check(weights_value());
  a->source_rig.add_to(sub, "-source", "source");
  a->target_rig.add_to(sub, "-target", "target");
  sub->callback([a] { run_match(*a); });
}

}  // namespace chainshift::cli
