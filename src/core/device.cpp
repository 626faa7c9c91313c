// The CPU device and clip preparation (see chainshift/device.h); the Vulkan device is src/gpu/device.cpp.
#include "chainshift/device.h"

#include <cstdlib>
#include <filesystem>

namespace chainshift {

namespace {

class CpuDevice final : public Device {
 public:
  explicit CpuDevice(std::string why) : why_(std::move(why)) {}
  bool gpu() const override { return false; }
  std::string description() const override { return why_.empty() ? "CPU" : "CPU (" + why_ + ")"; }
  Result<std::vector<DenseClip>> run(const std::vector<DeviceWork>& work, int threads, std::vector<std::string>*) override {
    std::vector<DenseClip> out;
    out.reserve(work.size());
    for (const DeviceWork& w : work) {
      if (!w.plan || !w.frames) return Error("Device::run: a work item without a plan or frames", ErrorCode::kInvalidArgument);
      Result<DenseClip> clip = retarget_clip(*w.plan, *w.frames, threads, w.contacts);
      if (!clip) return clip.error();
      out.push_back(std::move(clip).value());
    }
    return out;
  }

 private:
  std::string why_;
};

}  // namespace

Result<DeviceChoice> parse_device_choice(std::string_view text) {
  if (text == "cpu") return DeviceChoice::kCpu;
  if (text == "gpu") return DeviceChoice::kGpu;
  if (text == "auto") return DeviceChoice::kAuto;
  return Error("--device: '" + std::string(text) + "' is not one of cpu, gpu, auto", ErrorCode::kInvalidArgument);
}

std::string default_pipeline_cache_path() {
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

Result<ClipWork> prepare_clip(const Rig& source, const Rig& target, const ChainMapping& mapping, const RetargetSettings& settings,
                              const Clip& clip, const std::string& source_file, const std::string& target_file) {
  ClipWork w;
  w.name = clip.name;
  Result<RetargetPlan> plan = compile_plan(source, target, mapping, settings, &clip);
  if (!plan)
    return Error(source_file + " -> " + target_file + ": clip '" + clip.name + "': " + plan.error().what(), plan.error().code());
  w.plan = std::move(plan).value();
  const Skeleton& skeleton = *source.skeleton;
  w.frames = settings.fps > 0.0f ? sample_dense_at_rate(skeleton, clip, settings.fps) : sample_dense(skeleton, clip);
  if (auto given = settings.given_contacts.find(clip.name); given != settings.given_contacts.end()) {
    Result<std::vector<FootContact>> contacts = chainshift::given_contacts(skeleton, w.frames, given->second, source.frame.up, source.frame.height);
    if (!contacts)
      return Error(source_file + ": clip '" + clip.name + "': " + contacts.error().what(), contacts.error().code());
    w.contacts = std::move(contacts).value();
  } else {
    w.contacts = detect_contacts(skeleton, w.frames, w.plan.source_contact_joints, source.frame.up, source.frame.height, settings.contacts);
  }
  return w;
}

void append_work(const std::vector<ClipWork>& clips, std::vector<DeviceWork>* work) {
  for (const ClipWork& c : clips) work->push_back({&c.plan, &c.frames, &c.contacts});
}

std::unique_ptr<Device> make_cpu_device(std::string why) { return std::make_unique<CpuDevice>(std::move(why)); }

Result<std::unique_ptr<Device>> open_cpu_device(const DeviceOptions& options) {
  switch (options.choice) {
    case DeviceChoice::kCpu: return make_cpu_device();
    case DeviceChoice::kAuto: return make_cpu_device("auto: built without the Vulkan backend");
    case DeviceChoice::kGpu: break;
  }
  return Error("--device gpu: this chainshift was built without the Vulkan backend (libvulkan-dev, glslang-tools)",
               ErrorCode::kUnsupported);
}

}  // namespace chainshift
