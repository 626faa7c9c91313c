// The Vulkan loader opened at run time (src/gpu/vulkan_loader.cpp): its "not found" path. The
// loader is opened once per process, so each case runs in a fresh child process (a "threadsafe"
// death test re-runs this binary for the one case) with CHAINSHIFT_VULKAN_LOADER pointing at a
// library that does not exist. That every entry point chainshift calls has a forwarder is checked
// by the link itself: nothing links libvulkan, so a missing one is an undefined symbol.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <string>

#include "chainshift/gpu.h"
#include "vulkan_loader.h"

namespace chainshift::gpu {
namespace {

constexpr const char* kMissing = "libchainshift-test-no-such-vulkan.so.1";
const std::string kExpected = std::string("Vulkan loader ") + kMissing + " not found: install libvulkan1 or use --device cpu";

// Exits 0 when `ok`, else prints `why` and exits 1 (in the death test's child).
[[noreturn]] void finish(bool ok, const std::string& why) {
  if (!ok) std::fprintf(stderr, "%s\n", why.c_str());
  std::fflush(stderr);
  std::_Exit(ok ? 0 : 1);
}

TEST(VulkanLoader, MissingLoaderIsAClearContextError) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        ::setenv("CHAINSHIFT_VULKAN_LOADER", kMissing, 1);
        const Result<Context> context = Context::create();
        finish(!context && context.error().what() == kExpected,
               context ? "Context::create succeeded" : std::string("error: ") + context.error().what());
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(VulkanLoader, MissingLoaderMakesEveryCallFail) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        ::setenv("CHAINSHIFT_VULKAN_LOADER", kMissing, 1);
        std::uint32_t count = 7;
        const VkResult enumerate = vkEnumerateInstanceLayerProperties(&count, nullptr);
        VkInstance instance = VK_NULL_HANDLE;
        VkInstanceCreateInfo info{};
        info.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
        const VkResult create = vkCreateInstance(&info, nullptr, &instance);
        finish(enumerate == VK_ERROR_INITIALIZATION_FAILED && create == VK_ERROR_INITIALIZATION_FAILED && instance == VK_NULL_HANDLE &&
                   vkGetInstanceProcAddr(VK_NULL_HANDLE, "vkCreateInstance") == nullptr && vulkan_loader_missing() == kExpected &&
                   vulkan_symbol("vkCreateInstance") == nullptr,
               "a call went through without the loader, or the reason differs: '" + vulkan_loader_missing() + "'");
      },
      ::testing::ExitedWithCode(0), "");
}

TEST(VulkanLoader, DefaultNameIsTheSonameOfLibvulkan1) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_EXIT(
      {
        ::unsetenv("CHAINSHIFT_VULKAN_LOADER");
        finish(vulkan_loader_name() == "libvulkan.so.1", "name: " + vulkan_loader_name());
      },
      ::testing::ExitedWithCode(0), "");
}

}  // namespace
}  // namespace chainshift::gpu
