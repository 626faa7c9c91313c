// The Vulkan loader, opened at run time (src/gpu/vulkan_loader.cpp): nothing links libvulkan, so the
// command and the libraries start on a machine without libvulkan1, and only a Vulkan call needs it.
#pragma once

#include <string>

namespace chainshift::gpu {

// The loader's library: $CHAINSHIFT_VULKAN_LOADER when set and not empty (tests point it at a
// library that does not exist), else "libvulkan.so.1".
std::string vulkan_loader_name();

// Empty when the loader is loaded (opened on the first call, once per process); otherwise the
// user-facing reason: "Vulkan loader libvulkan.so.1 not found: install libvulkan1 or use --device cpu".
const std::string& vulkan_loader_missing();

// The loader's entry point `name` (dlsym), or null when the loader or the symbol is missing.
void* vulkan_symbol(const char* name);

}  // namespace chainshift::gpu
