// libFuzzer harness: the armature file reader (read_armature_file) and, when the file reads, its
// edits applied to a rig built from the BVH seed CHAINSHIFT_FUZZ_RIG (make_rig: hand chains, controls,
// attach and rename looked up by joint and chain name), as `--armature-source F` does.
#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const chainshift::Character character = chainshift::io::read_bvh(CHAINSHIFT_FUZZ_RIG).take();
  const std::string path = chainshift::fuzz::write_input("armature.json", data, size);
  const chainshift::Result<chainshift::ArmatureEdits> edits = chainshift::io::read_armature_file(path);
  chainshift::fuzz::expect_clean(edits, path);
  if (edits.ok()) {
    chainshift::ArmatureOptions options;
    options.edits = edits.value();
    chainshift::fuzz::expect_clean(chainshift::make_rig(character, options), character.path);  // errors name the rig
  }
  return 0;
}
