// Files for the test binaries: a temporary folder per test, whole-file reads and writes. No
// chainshift library needed (the CLI tests use it too).
#pragma once

#include <sys/mount.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>

namespace chainshift::testing {

// A fresh, empty folder under the system temp dir, removed when the object dies.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
    path = std::filesystem::temp_directory_path() /
           ("chainshift_" + std::string(info ? info->test_suite_name() : "t") + "_" + (info ? info->name() : "x") + "_" +
            std::to_string(::getpid()));
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  std::string file(const std::string& name) const { return (path / name).string(); }
};

inline std::string read_all(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

inline void write_all(const std::filesystem::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

// A small tmpfs mounted on `folder` (created) while the object lives, for disk-full tests. Mounting
// needs root: where it fails, mounted() is false and why() says so (the test skips, which CI=true
// turns into a failure).
class SmallDisk {
 public:
  SmallDisk(const std::filesystem::path& folder, const std::string& size) : folder_(folder.string()) {
    std::filesystem::create_directories(folder);
    if (::getuid() != 0)
      why_ = "not root";
    else if (::mount("tmpfs", folder_.c_str(), "tmpfs", 0, ("size=" + size).c_str()) != 0)
      why_ = std::strerror(errno);
    else
      mounted_ = true;
  }
  ~SmallDisk() {
    if (mounted_) ::umount(folder_.c_str());
  }
  SmallDisk(const SmallDisk&) = delete;
  SmallDisk& operator=(const SmallDisk&) = delete;
  bool mounted() const { return mounted_; }
  std::string why() const { return "cannot mount a small tmpfs here (needs root): " + why_; }

 private:
  std::string folder_, why_;
  bool mounted_ = false;
};

}  // namespace chainshift::testing
