// Where the per-frame routine runs, for a host that bakes clips: the CPU (retarget_clip on its
// threads) or a Vulkan device (gpu::VulkanRetargeter), chosen as `cpu`, `gpu` or `auto` with
// fallback, and the preparation of one clip (plan + dense source frames) that either runs.
//
//   prepare_clip(rigs, mapping, settings, clip) --> ClipWork --> Device::run(work) --> DenseClips
//
// open_cpu_device() is here (no Vulkan needed); gpu::open_device() (chainshift/gpu.h) opens any of
// the three choices when the Vulkan backend is built.
#pragma once

#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "chainshift/contacts.h"
#include "chainshift/error.h"
#include "chainshift/matching.h"
#include "chainshift/retarget.h"

namespace chainshift {

// cpu:  retarget_clip() on the CPU threads.
// gpu:  the Vulkan backend on the best Vulkan device, lavapipe included; no device is an Error.
//       Plans the kernel does not cover run on the CPU and a note says so.
// auto: a hardware Vulkan GPU when one exists, else the CPU. A CPU implementation of Vulkan
//       (lavapipe, SwiftShader) does not count: the CPU path is faster on the same cores.
enum class DeviceChoice { kCpu, kGpu, kAuto };
Result<DeviceChoice> parse_device_choice(std::string_view text);  // "cpu", "gpu", "auto"

struct DeviceOptions {
  DeviceChoice choice = DeviceChoice::kAuto;
  // The Vulkan pipeline cache file (read when the device opens, written when it closes); empty: no
  // disk cache. default_pipeline_cache_path() is the usual place.
  std::string pipeline_cache_path;
};

// $XDG_CACHE_HOME/chainshift/pipelines.bin (or ~/.cache/chainshift/pipelines.bin), its folder made
// when missing; empty when neither variable is set or the folder cannot be made.
std::string default_pipeline_cache_path();

// One clip's plan and dense source frames (sampled at settings.fps when > 0): what a device runs,
// and the source's foot contacts (detect_contacts on the plan's source feet).
struct ClipWork {
  std::string name;
  RetargetPlan plan;
  DenseClip frames;
  std::vector<FootContact> contacts;
};

// compile_plan + sampling + foot contacts for one clip. Errors name both files and the clip.
Result<ClipWork> prepare_clip(const Rig& source, const Rig& target, const ChainMapping& mapping, const RetargetSettings& settings,
                              const Clip& clip, const std::string& source_file, const std::string& target_file);

// One item of a run: a plan (with its settings applied) and the dense source frames, both alive
// during run().
struct DeviceWork {
  const RetargetPlan* plan = nullptr;
  const DenseClip* frames = nullptr;
  const std::vector<FootContact>* contacts = nullptr;  // the source's, for planting (may be null)
};

// One DeviceWork per clip, appended to *work (the clips must stay where they are during run()).
void append_work(const std::vector<ClipWork>& clips, std::vector<DeviceWork>* work);

class Device {
 public:
  virtual ~Device() = default;
  virtual bool gpu() const = 0;
  // "CPU" or "GPU: <device name> (Vulkan)", and why (for auto).
  virtual std::string description() const = 0;
  // Every work item, in order (on the GPU: one batch, one submission when the buffers allow).
  // `threads` is for the CPU (0: all cores). Messages a user must see (a plan run on the CPU
  // instead) are appended to *notes (may be null). The CPU device may run on several threads at
  // once; the GPU device one call at a time.
  virtual Result<std::vector<DenseClip>> run(const std::vector<DeviceWork>& work, int threads, std::vector<std::string>* notes) = 0;
};

// The CPU device; `why` (may be empty) is shown in its description.
std::unique_ptr<Device> make_cpu_device(std::string why = "");

// For a build without the Vulkan backend: kCpu and kAuto give the CPU (auto says why), kGpu is an
// Error (kUnsupported).
Result<std::unique_ptr<Device>> open_cpu_device(const DeviceOptions& options);

}  // namespace chainshift
