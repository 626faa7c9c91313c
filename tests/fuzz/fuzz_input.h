// Shared by the libFuzzer harnesses: the readers take file paths, so each input is written to one
// file per process and read from there: in a private folder (reused) under $CHAINSHIFT_FUZZ_WORK
// (tests/fuzz/run.sh makes one in /dev/shm, where rewriting the file costs no disk filesystem's
// truncate, and removes it: libFuzzer ends its processes without running atexit handlers) or, when
// that is not set, under the system's temporary folder, removed at a normal exit.
#pragma once

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

namespace chainshift::fuzz {

inline const std::filesystem::path& work_folder() {
  static const std::filesystem::path folder = [] {
    const char* work = std::getenv("CHAINSHIFT_FUZZ_WORK");
    const std::filesystem::path base = work && *work ? std::filesystem::path(work) : std::filesystem::temp_directory_path();
    std::filesystem::path p = base / ("chainshift_fuzz_" + std::to_string(::getpid()));
    std::filesystem::create_directories(p);
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(work_folder(), ec);
    });
    return p;
  }();
  return folder;
}

// Writes the input to work_folder()/name and returns that path.
inline std::string write_input(const std::string& name, const uint8_t* data, size_t size) {
  const std::filesystem::path path = work_folder() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  return path.string();
}

// A reader must never throw: it returns its error. (An escaping exception aborts the run, and
// libFuzzer keeps the input.)
template <class R>
void expect_clean(const R& result, const std::string& path) {
  if (!result.ok() && std::string(result.error().what()).rfind(path, 0) != 0) std::abort();  // messages start with the file
}

}  // namespace chainshift::fuzz
