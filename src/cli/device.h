// `--device cpu|gpu|auto` for retarget and bake: the library's device choice (chainshift/device.h),
// opened with the usual pipeline cache.
#pragma once

#include <memory>
#include <string>

#include "chainshift/device.h"

namespace chainshift::cli {

// Throws Error for an unknown choice and for "gpu" without a usable Vulkan device.
std::unique_ptr<Device> open_device(const std::string& choice);

}  // namespace chainshift::cli
