#include "shaders.h"

#include <cstdint>

#include "retarget_comp_spv.h"  // generated: const uint32_t retarget_comp_spv[]

namespace chainshift::gpu {

std::span<const std::uint32_t> retarget_shader_spirv() { return retarget_comp_spv; }

}  // namespace chainshift::gpu
