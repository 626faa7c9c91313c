#include "device.h"

#if defined(CHAINSHIFT_WITH_GPU)
#include "chainshift/gpu.h"
#endif

namespace chainshift::cli {

std::unique_ptr<Device> open_device(const std::string& choice) {
  DeviceOptions options;
  options.choice = parse_device_choice(choice).take();
  options.pipeline_cache_path = default_pipeline_cache_path();
#if defined(CHAINSHIFT_WITH_GPU)
  return gpu::open_device(options).take();
#else
  return open_cpu_device(options).take();
#endif
}

}  // namespace chainshift::cli
