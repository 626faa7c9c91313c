// libFuzzer harness: the BVH reader (read_bvh) on arbitrary bytes.
#include "chainshift/io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = chainshift::fuzz::write_input("input.bvh", data, size);
  chainshift::fuzz::expect_clean(chainshift::io::read_bvh(path), path);
  return 0;
}
