# GPU backend (filled in by the Vulkan work).
