// libFuzzer harness: the glTF reader on a binary container (.glb: header, JSON and BIN chunks).
#include "chainshift/io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = chainshift::fuzz::write_input("input.glb", data, size);
  chainshift::fuzz::expect_clean(chainshift::io::read_gltf(path), path);
  return 0;
}
