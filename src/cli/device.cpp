// The CPU and GPU devices behind `--device` (see device.h).
#include "device.h"

#include <algorithm>
#include <cstdlib>
#include <filesystem>

#if defined(CHAINSHIFT_WITH_GPU)
#include "chainshift/gpu.h"
#endif

namespace chainshift::cli {

namespace {

class CpuDevice final : public Device {
 public:
  explicit CpuDevice(std::string why) : why_(std::move(why)) {}
  bool gpu() const override { return false; }
  std::string description() const override { return why_.empty() ? "CPU" : "CPU (" + why_ + ")"; }
  std::vector<DenseClip> run(const std::vector<DeviceWork>& work, int threads, std::vector<std::string>*) override {
    std::vector<DenseClip> out;
    out.reserve(work.size());
    for (const DeviceWork& w : work) out.push_back(retarget_clip(*w.plan, *w.settings, *w.frames, threads));
    return out;
  }

 private:
  std::string why_;
};

#if defined(CHAINSHIFT_WITH_GPU)
// $XDG_CACHE_HOME/chainshift (or ~/.cache/chainshift)/pipelines.bin when that folder can be made;
// empty (no disk cache) otherwise.
std::string pipeline_cache_path() {
  namespace fs = std::filesystem;
  fs::path dir;
  if (const char* xdg = std::getenv("XDG_CACHE_HOME"); xdg && *xdg)
    dir = fs::path(xdg) / "chainshift";
  else if (const char* home = std::getenv("HOME"); home && *home)
    dir = fs::path(home) / ".cache" / "chainshift";
  else
    return {};
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (!fs::is_directory(dir, ec)) return {};
  return (dir / "pipelines.bin").string();
}

class GpuDevice final : public Device {
 public:
  GpuDevice(gpu::Context context, std::string why) : context_(std::move(context)), why_(std::move(why)) {
    gpu::RetargeterOptions o;
    o.log = [](const std::string&) {};  // run() says which clips fall back, in the user's terms
    retargeter_ = std::make_unique<gpu::VulkanRetargeter>(context_, std::move(o));
  }
  ~GpuDevice() override { retargeter_.reset(); }  // before the context

  bool gpu() const override { return true; }
  std::string description() const override {
    std::string d = "GPU: " + context_.device_name() + " (Vulkan" + (context_.is_cpu_device() ? ", a CPU implementation" : "") + ")";
    return why_.empty() ? d : d + " (" + why_ + ")";
  }
  std::vector<DenseClip> run(const std::vector<DeviceWork>& work, int, std::vector<std::string>* notes) override {
    retargeter_->clear_plans();
    std::vector<gpu::Job> jobs;
    jobs.reserve(work.size());
    for (const DeviceWork& w : work) {
      gpu::Job j;
      j.plan = retargeter_->add_plan(*w.plan, *w.settings);
      j.source = w.frames;
      if (!retargeter_->on_gpu(j.plan) && notes) {
        const std::string n = "clips run on the CPU instead of the GPU where " + retargeter_->fallback_reason(j.plan);
        if (std::find(notes->begin(), notes->end(), n) == notes->end()) notes->push_back(n);
      }
      jobs.push_back(j);
    }
    return retargeter_->run(jobs);
  }

 private:
  gpu::Context context_;
  std::string why_;
  std::unique_ptr<gpu::VulkanRetargeter> retargeter_;
};
#endif

}  // namespace

ClipWork prepare_clip(const Rig& source, const Rig& target, const ChainMapping& mapping, const RetargetSettings& settings,
                      const Skeleton& source_skeleton, const Clip& clip, const std::string& source_file,
                      const std::string& target_file) {
  ClipWork w;
  w.name = clip.name;
  try {
    w.plan = compile_plan(source, target, mapping, settings, &clip);
  } catch (const Error& e) {
    throw Error(source_file + " -> " + target_file + ": clip '" + clip.name + "': " + e.what());
  }
  w.frames = settings.fps > 0.0f ? sample_dense_at_rate(source_skeleton, clip, settings.fps) : sample_dense(source_skeleton, clip);
  return w;
}

void append_work(const std::vector<ClipWork>& clips, const RetargetSettings& settings, std::vector<DeviceWork>* work) {
  for (const ClipWork& c : clips) work->push_back({&c.plan, &settings, &c.frames});
}

std::unique_ptr<Device> Device::open(const std::string& choice) {
  if (choice != "cpu" && choice != "gpu" && choice != "auto") throw Error("--device: '" + choice + "' is not one of cpu, gpu, auto");
  if (choice == "cpu") return std::make_unique<CpuDevice>("");
#if defined(CHAINSHIFT_WITH_GPU)
  gpu::ContextOptions o;
  o.pipeline_cache_path = pipeline_cache_path();
  auto context = gpu::Context::create(o);
  if (!context) {
    if (choice == "gpu") throw Error(std::string("--device gpu: no usable Vulkan device: ") + context.error().what());
    return std::make_unique<CpuDevice>(std::string("auto: no Vulkan device: ") + context.error().what());
  }
  gpu::Context c = std::move(context).take();
  if (choice == "auto" && c.is_cpu_device())
    return std::make_unique<CpuDevice>("auto: the only Vulkan device, " + c.device_name() +
                                       ", is a CPU implementation; --device gpu uses it");
  if (choice == "gpu") return std::make_unique<GpuDevice>(std::move(c), "");
  // auto: a device whose pipeline cannot be built (driver or memory failure) means the CPU.
  const std::string name = c.device_name();
  try {
    return std::make_unique<GpuDevice>(std::move(c), "auto");
  } catch (const Error& e) {
    return std::make_unique<CpuDevice>("auto: the Vulkan backend failed on " + name + ": " + e.what());
  }
#else
  if (choice == "gpu") throw Error("--device gpu: this chainshift was built without the Vulkan backend (libvulkan-dev, glslang-tools)");
  return std::make_unique<CpuDevice>("auto: built without the Vulkan backend");
#endif
}

}  // namespace chainshift::cli
