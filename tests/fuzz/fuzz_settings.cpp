// libFuzzer harness: the retarget settings reader (parse_settings, in memory, and read_settings).
#include "chainshift/io.h"
#include "fuzz_input.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  chainshift::fuzz::expect_clean(chainshift::io::parse_settings("settings.json", text), "settings.json");
  if (size % 8 == 0) {  // the file path too, on a share of the inputs
    const std::string path = chainshift::fuzz::write_input("settings.json", data, size);
    chainshift::fuzz::expect_clean(chainshift::io::read_settings(path), path);
  }
  return 0;
}
