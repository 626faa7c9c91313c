// The state `chainshift view` tunes, without any window: the two characters and rigs, the match
// weights, the chain mapping and the RetargetSettings (the structures `match`, `retarget` and the
// settings file use), and the retarget of the current clip made from them exactly as
// `chainshift retarget --device cpu` makes it (prepare_clip, then the CPU device). The window and
// the --script actions edit the fields and call update(); save_mapping, save_settings and bake write
// the files `retarget --mapping F --settings F` reads back to the same output, byte for byte.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "chainshift/character.h"
#include "chainshift/device.h"
#include "chainshift/matching.h"
#include "chainshift/retarget.h"
#include "common.h"

namespace chainshift::view {

// What a drag in the mapping table carries: a source chain (-1: the "unpaired" chip) and the target
// chain whose row it was dragged from (-1: from the list of source chains).
struct PairDrag {
  int source_chain = -1;
  int from_target = -1;
};

struct SessionFiles {
  std::string source, target;  // as given on the command line (they name the characters in saved mappings)
  std::string mapping, settings;  // the files read at start (may be empty)
};

class Session {
 public:
  // `source` and `target` (and the skeletons the rigs point at) must outlive the session. `inputs`:
  // the files of the run, which save and bake never overwrite.
  Session(const Character& source, const Character& target, Rig source_rig, Rig target_rig, SessionFiles files, cli::RunInputs inputs);

  // ---- What the window edits (call update() after a change) ----
  MatchWeights weights;
  ChainMapping mapping;
  RetargetSettings settings;
  int clip = 0;  // index into the source's clips

  const Character& source() const { return source_; }
  const Character& target() const { return target_; }
  const Rig& source_rig() const { return source_rig_; }
  const Rig& target_rig() const { return target_rig_; }
  const SessionFiles& files() const { return files_; }

  // The mapping from the weights (match_chains), replacing every edit of the pairs.
  void rematch();
  // Target chain `target_chain` takes `source_chain` (-1: none), its score and confidence as
  // match_chains scores them (confidence: the score minus the best of any other source chain).
  void set_pair(int target_chain, int source_chain);
  // A drop in the mapping table, through set_pair, so it is the pick-list's edit: onto target chain
  // `onto_target`'s row, that chain takes the dragged source chain (the "unpaired" chip: none);
  // onto the "unpaired" zone (onto_target -1), the row the drag came from is left unpaired. False
  // (nothing changes) for a drop that edits nothing: a chain from the list onto the zone.
  bool drop_pair(const PairDrag& drag, int onto_target);
  // A settings key by its JSON pointer into the settings document (settings_to_json), e.g.
  // "/defaults/d" or "/chains/leg.L/ik", to `value` (JSON text: 0.5, "ccd", true); read back
  // through the settings reader, so its checks and messages apply. Errors: a bad pointer or value.
  Status set_setting(const std::string& pointer, const std::string& value);
  // The settings of one target chain as they apply (its entry, or the defaults), and a writable
  // entry for it (made from the defaults when it has none).
  const ChainSettings& chain_settings(int target_chain) const;
  ChainSettings& edit_chain(int target_chain);

  // Retargets the current clip with the current mapping and settings (CPU, all threads). On error
  // the previous result stays.
  Status update();
  std::uint64_t revision() const { return revision_; }  // grows with every successful update()
  const ClipWork& work() const { return work_; }         // plan, source frames, contacts
  const DenseClip& result() const { return result_; }    // the target's frames

  // The files: the mapping (as `match -o` writes it), the settings (read by --settings), and the
  // current clip retargeted, or with `all_clips` every source clip (OUT.glb/.gltf: the target's
  // asset and the clips, named as `retarget` names them; OUT.bvh: the target skeleton and the one
  // clip). None may replace an input of the run.
  Status save_mapping(const std::string& path) const;
  Status save_settings(const std::string& path) const;
  Status bake(const std::string& path, bool all_clips = false) const;

 private:
  const Character& source_;
  const Character& target_;
  Rig source_rig_, target_rig_;
  SessionFiles files_;
  cli::RunInputs inputs_;
  std::unique_ptr<Device> device_;
  ClipWork work_;
  DenseClip result_;
  std::uint64_t revision_ = 0;
};

}  // namespace chainshift::view
