// The command without the Vulkan loader (issue 13 item 5): build/chainshift does not need
// libvulkan.so.1 to start (it is opened at run time by src/gpu/vulkan_loader.cpp), `--device cpu`
// retargets as before, `auto` says why it chose the CPU, and `--device gpu` fails cleanly with the
// loader's name and what to do. The loader is made unfindable with CHAINSHIFT_VULKAN_LOADER, the
// name the command dlopens, pointed at a library that does not exist.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "run_chainshift.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using testing::read_all;
using testing::run_chainshift;
using testing::RunResult;
using testing::TempDir;

constexpr const char* kMissingLoader = "libchainshift-test-no-such-vulkan.so.1";

std::string data_path(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

// A tool's standard output (readelf, ldd), or "" when it cannot be run.
std::string output_of(const std::string& command) {
  std::string out;
  const std::unique_ptr<FILE, int (*)(FILE*)> pipe(popen(command.c_str(), "r"), pclose);
  if (!pipe) return out;
  char buffer[4096];
  for (size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe.get())) > 0;) out.append(buffer, n);
  return out;
}

// Runs the command with CHAINSHIFT_VULKAN_LOADER set to a library that does not exist (and
// CHAINSHIFT_DEVICE_NODES=any, so that `auto` tries Vulkan on a machine without a GPU's device node).
RunResult run_without_loader(const std::vector<std::string>& args) {
  ::setenv("CHAINSHIFT_VULKAN_LOADER", kMissingLoader, 1);
  ::setenv("CHAINSHIFT_DEVICE_NODES", "any", 1);
  RunResult r = run_chainshift(args);
  ::unsetenv("CHAINSHIFT_VULKAN_LOADER");
  ::unsetenv("CHAINSHIFT_DEVICE_NODES");
  return r;
}

TEST(VulkanLoader, CommandDoesNotNeedLibvulkan) {
  const std::string dynamic = output_of(std::string("readelf -d '") + CHAINSHIFT_EXE + "' 2>&1");
  ASSERT_NE(dynamic.find("(NEEDED)"), std::string::npos) << "readelf -d gave no NEEDED entries:\n" << dynamic;
  EXPECT_EQ(dynamic.find("libvulkan"), std::string::npos) << "build/chainshift links libvulkan:\n" << dynamic;
  // Nor through a library it needs (ldd lists the whole tree).
  const std::string libraries = output_of(std::string("ldd '") + CHAINSHIFT_EXE + "' 2>&1");
  ASSERT_NE(libraries.find("libc.so"), std::string::npos) << libraries;
  EXPECT_EQ(libraries.find("libvulkan"), std::string::npos) << libraries;
}

TEST(VulkanLoader, CpuRetargetsWithoutTheLoader) {
  const TempDir dir;
  const std::string without = (dir.path / "without.glb").string(), with = (dir.path / "with.glb").string();
  const RunResult r = run_without_loader({"retarget", data_path("cmu_01_01.bvh"), data_path("RobotExpressive.glb"), "-o",
                                          without, "--device", "cpu"});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  EXPECT_NE(r.out.find("on CPU"), std::string::npos) << r.out;
  // The same bytes as a run that could have opened Vulkan.
  const RunResult normal =
      run_chainshift({"retarget", data_path("cmu_01_01.bvh"), data_path("RobotExpressive.glb"), "-o", with, "--device", "cpu"});
  ASSERT_TRUE(normal.succeeded()) << normal.describe();
  EXPECT_EQ(read_all(without), read_all(with));
}

TEST(VulkanLoader, AutoFallsBackToTheCpuAndSaysWhy) {
  const TempDir dir;
  const RunResult r = run_without_loader({"retarget", data_path("cesiumman_walk.bvh"), data_path("cesiumman/CesiumMan.gltf"),
                                          "-o", (dir.path / "out.bvh").string()});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  EXPECT_NE(r.out.find(std::string("CPU (auto: no Vulkan device: Vulkan loader ") + kMissingLoader +
                       " not found: install libvulkan1 or use --device cpu)"),
            std::string::npos)
      << r.out;
}

// `auto` on a machine without a GPU's device node takes the CPU without opening Vulkan, and says so;
// with one it asks Vulkan as before.
TEST(VulkanLoader, AutoWithoutAGpuDeviceNodeSkipsVulkan) {
  const TempDir dir;
  std::error_code ec;
  bool node = fs::exists("/dev/nvidia0", ec) || fs::exists("/dev/nvidiactl", ec) || fs::exists("/dev/mali0", ec) ||
              fs::exists("/dev/kgsl-3d0", ec) || fs::exists("/dev/pvr_sync", ec) || fs::exists("/dev/dxg", ec);
  for (fs::directory_iterator it("/dev/dri", ec), end; !ec && it != end; it.increment(ec))
    node = node || it->path().filename().string().rfind("renderD", 0) == 0;
  const RunResult r = run_chainshift({"retarget", data_path("cesiumman_walk.bvh"), data_path("cesiumman/CesiumMan.gltf"), "-o",
                                      (dir.path / "out.bvh").string()});
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const bool skipped = r.out.find("on CPU (auto: no GPU device node (/dev/dri/renderD*, /dev/nvidia0, ...); --device gpu "
                                  "tries Vulkan anyway)") != std::string::npos;
  EXPECT_EQ(skipped, !node) << (node ? "a GPU device node exists, yet auto did not ask Vulkan:\n" : "no GPU device node:\n") << r.out;
}

TEST(VulkanLoader, GpuFailsCleanlyNamingTheLoader) {
  const TempDir dir;
  const std::string out = (dir.path / "out.bvh").string();
  const RunResult r = run_without_loader({"retarget", data_path("cesiumman_walk.bvh"), data_path("cesiumman/CesiumMan.gltf"),
                                          "-o", out, "--device", "gpu"});
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find(std::string("--device gpu: no usable Vulkan device: Vulkan loader ") + kMissingLoader +
                       " not found: install libvulkan1 or use --device cpu"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(out));
}

}  // namespace
}  // namespace chainshift
