// libFuzzer harness: the FBX reader (read_fbx: assimp's FBX importer, binary and ASCII, then
// chainshift's skeleton, bind pose, units/axes and take code on assimp's scene).
#include "chainshift/io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = chainshift::fuzz::write_input("input.fbx", data, size);
  chainshift::fuzz::expect_clean(chainshift::io::read_fbx(path), path);
  return 0;
}
