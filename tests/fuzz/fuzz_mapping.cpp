// libFuzzer harness: the mapping reader (read_mapping, against two rigs built once from the BVH seed
// CHAINSHIFT_FUZZ_RIG) and the armature reader (read_armature_file) on the same bytes.
#include <cstdlib>

#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const chainshift::Character character = chainshift::io::read_bvh(CHAINSHIFT_FUZZ_RIG).take();
  static const chainshift::Rig rig = chainshift::make_rig(character).take();
  const std::string path = chainshift::fuzz::write_input("mapping.json", data, size);
  chainshift::Rig source = rig, target = rig;  // read_mapping replaces their chains
  chainshift::fuzz::expect_clean(chainshift::io::read_mapping(path, source, target), path);
  chainshift::fuzz::expect_clean(chainshift::io::read_armature_file(path), path);
  return 0;
}
