// SPIR-V of shaders/*.comp, compiled by glslangValidator at build time and embedded (cmake/gpu.cmake).
#pragma once

#include <cstdint>
#include <span>

namespace chainshift::gpu {

std::span<const std::uint32_t> retarget_shader_spirv();

}  // namespace chainshift::gpu
