// `--device cpu|gpu|auto` for retarget and bake: where the per-frame routine runs.
//
// cpu:  retarget_clip() on the CPU threads.
// gpu:  the Vulkan backend (src/gpu) on the best Vulkan device, lavapipe included; no device is an
//       Error. Plans the shader does not cover (CCD or Jacobian chains) run on the CPU and a note says so.
// auto: a hardware Vulkan GPU when one exists, else the CPU. A CPU implementation of Vulkan
//       (lavapipe, SwiftShader) does not count: the CPU path is faster on the same cores.
// The choice and its reason are in description(); the CLI prints it.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "chainshift/matching.h"
#include "chainshift/retarget.h"

namespace chainshift::cli {

// One clip to retarget: the plan, its settings and the dense source frames (alive during run()).
struct DeviceWork {
  const RetargetPlan* plan = nullptr;
  const RetargetSettings* settings = nullptr;
  const DenseClip* frames = nullptr;
};

// One clip's plan and dense source frames (sampled at settings.fps when > 0): what a device runs.
struct ClipWork {
  std::string name;
  RetargetPlan plan;
  DenseClip frames;
};

// compile_plan + sampling for one clip; an Error names both files and the clip.
ClipWork prepare_clip(const Rig& source, const Rig& target, const ChainMapping& mapping, const RetargetSettings& settings,
                      const Skeleton& source_skeleton, const Clip& clip, const std::string& source_file,
                      const std::string& target_file);

// One DeviceWork per clip, appended to *work (the clips must stay where they are during run()).
void append_work(const std::vector<ClipWork>& clips, const RetargetSettings& settings, std::vector<DeviceWork>* work);

class Device {
 public:
  // Throws Error for an unknown choice and for "gpu" without a usable Vulkan device.
  static std::unique_ptr<Device> open(const std::string& choice);
  virtual ~Device() = default;

  virtual bool gpu() const = 0;
  // "CPU" or "GPU: <device name> (Vulkan)", and why (for auto).
  virtual std::string description() const = 0;
  // Every work item, in order (on the GPU: one batch, one submission when the buffers allow).
  // `threads` is for the CPU (0: all cores). Messages a user must see (a plan run on the CPU
  // instead) are appended to *notes (may be null). The CPU device may run on several threads at
  // once (bake's workers); the GPU device one call at a time.
  virtual std::vector<DenseClip> run(const std::vector<DeviceWork>& work, int threads, std::vector<std::string>* notes) = 0;
};

}  // namespace chainshift::cli
