// libFuzzer harness: the glTF reader on a JSON document (.gltf; buffers as data: URIs, or the file
// "buffer.bin" beside it, which holds 64 bytes). Confinement stays on: a URI that leaves the
// folder must be refused, never read.
#include "chainshift/io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static const bool beside = [] {
    const std::string bytes(64, '\0');
    chainshift::fuzz::write_input("buffer.bin", reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size());
    return true;
  }();
  (void)beside;
  const std::string path = chainshift::fuzz::write_input("input.gltf", data, size);
  chainshift::fuzz::expect_clean(chainshift::io::read_gltf(path), path);
  return 0;
}
