// The Vulkan device behind DeviceChoice::kGpu and kAuto (see chainshift/device.h).
#include <algorithm>
#include <optional>

#include "chainshift/device.h"
#include "chainshift/gpu.h"

namespace chainshift::gpu {

namespace {

class GpuDevice final : public Device {
 public:
  ~GpuDevice() override { retargeter_.reset(); }  // before the context

  static Result<std::unique_ptr<Device>> open(Context context, std::string why) {
    auto owned = std::make_unique<Context>(std::move(context));
    RetargeterOptions o;
    o.log = [](const std::string&) {};  // run() says which clips fall back, in the user's terms
    Result<VulkanRetargeter> r = VulkanRetargeter::create(*owned, std::move(o));
    if (!r) return r.error();
    auto device = std::unique_ptr<GpuDevice>(new GpuDevice(std::move(owned), std::move(r).value(), std::move(why)));
    return std::unique_ptr<Device>(std::move(device));
  }

  bool gpu() const override { return true; }
  std::string description() const override {
    std::string d = "GPU: " + context_->device_name() + " (Vulkan" + (context_->is_cpu_device() ? ", a CPU implementation" : "") + ")";
    return why_.empty() ? d : d + " (" + why_ + ")";
  }
  Result<std::vector<DenseClip>> run(const std::vector<DeviceWork>& work, int, std::vector<std::string>* notes) override {
    if (Status s = retargeter_->clear_plans(); !s) return s.error();
    std::vector<Job> jobs;
    jobs.reserve(work.size());
    for (const DeviceWork& w : work) {
      if (!w.plan || !w.frames) return Error("Device::run: a work item without a plan or frames", ErrorCode::kInvalidArgument);
      Result<int> plan = retargeter_->add_plan(*w.plan);
      if (!plan) return plan.error();
      Job j;
      j.plan = plan.value();
      j.source = w.frames;
      j.contacts = w.contacts;  // planted on the GPU, as retarget_clip plants them
      if (!retargeter_->on_gpu(j.plan)) {
        const std::string n = "clips run on the CPU instead of the GPU where " + retargeter_->fallback_reason(j.plan);
        if (notes && std::find(notes->begin(), notes->end(), n) == notes->end()) notes->push_back(n);
      }
      jobs.push_back(j);
    }
    return retargeter_->run(jobs);
  }

 private:
  GpuDevice(std::unique_ptr<Context> context, VulkanRetargeter retargeter, std::string why)
      : context_(std::move(context)), retargeter_(std::move(retargeter)), why_(std::move(why)) {}
  std::unique_ptr<Context> context_;  // on the heap: the retargeter keeps a reference to it
  std::optional<VulkanRetargeter> retargeter_;
  std::string why_;
};

}  // namespace

Result<std::unique_ptr<Device>> open_device(const DeviceOptions& options) {
  if (options.choice == DeviceChoice::kCpu) return make_cpu_device();
  ContextOptions o;
  o.pipeline_cache_path = options.pipeline_cache_path;
  Result<Context> context = Context::create(o);
  if (!context) {
    if (options.choice == DeviceChoice::kGpu)
      return Error(std::string("--device gpu: no usable Vulkan device: ") + context.error().what(), context.error().code(),
                   context.error().detail());
    return make_cpu_device(std::string("auto: no Vulkan device: ") + context.error().what());
  }
  Context c = std::move(context).value();
  if (options.choice == DeviceChoice::kAuto && c.is_cpu_device())
    return make_cpu_device("auto: the only Vulkan device, " + c.device_name() + ", is a CPU implementation; --device gpu uses it");
  if (options.choice == DeviceChoice::kGpu) return GpuDevice::open(std::move(c), "");
  // auto: a device whose pipeline cannot be built (driver or memory failure) means the CPU.
  const std::string name = c.device_name();
  Result<std::unique_ptr<Device>> device = GpuDevice::open(std::move(c), "auto");
  if (!device) return make_cpu_device("auto: the Vulkan backend failed on " + name + ": " + device.error().what());
  return device;
}

}  // namespace chainshift::gpu
