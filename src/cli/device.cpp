#include "device.h"

#include <cstdlib>
#include <filesystem>
#include <string>

#if defined(CHAINSHIFT_WITH_GPU)
#include "chainshift/gpu.h"
#endif

namespace chainshift::cli {

namespace {

// True when the machine shows a GPU's device node: a DRM render node (every Mesa driver: Intel,
// AMD, Nouveau, Panfrost, Turnip, ...), NVIDIA's driver, or the vendor nodes of Mali, Adreno (KGSL),
// PowerVR and WSL's GPU. Without one no Vulkan driver can reach a hardware GPU, so `auto` takes the
// CPU without creating a Vulkan instance, which loads every installed driver (about 0.25 s here:
// Mesa's lavapipe brings LLVM) only to find lavapipe. CHAINSHIFT_DEVICE_NODES=any skips the check.
bool gpu_device_node_present() {
  if (const char* any = std::getenv("CHAINSHIFT_DEVICE_NODES"); any && std::string(any) == "any") return true;
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const char* node : {"/dev/nvidia0", "/dev/nvidiactl", "/dev/mali0", "/dev/kgsl-3d0", "/dev/pvr_sync", "/dev/dxg"})
    if (fs::exists(node, ec)) return true;
  for (fs::directory_iterator it("/dev/dri", ec), end; !ec && it != end; it.increment(ec))
    if (it->path().filename().string().rfind("renderD", 0) == 0) return true;
  return false;
}

}  // namespace

std::unique_ptr<Device> open_device(const std::string& choice) {
  DeviceOptions options;
  options.choice = parse_device_choice(choice).take();
  options.pipeline_cache_path = default_pipeline_cache_path();
#if defined(CHAINSHIFT_WITH_GPU)
  if (options.choice == DeviceChoice::kAuto && !gpu_device_node_present())
    return make_cpu_device("auto: no GPU device node (/dev/dri/renderD*, /dev/nvidia0, ...); --device gpu tries Vulkan anyway");
  return gpu::open_device(options).take();
#else
  return open_cpu_device(options).take();
#endif
}

}  // namespace chainshift::cli
