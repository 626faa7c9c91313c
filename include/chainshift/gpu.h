// The Vulkan compute backend (docs/method.md §6 on the GPU): a device context, own or borrowed, and the
// batched retargeter that evaluates RetargetPlans on many (plan, clip, frame range) jobs in one
// submission.
//
// Flow: Context (own instance/device, or a host's) --> VulkanRetargeter(context)
//       add_plan(plan) uploads the plan tables once --> run(jobs) --> one DenseClip per job,
//       equal to retarget_clip() on the same frames (1e-4 of height, 1e-3 rad; float32 on both).
//
// What runs on the GPU: the whole per-frame routine of retarget_clip() (source FK, root transfer,
// imitation with chords, same-rig translation offsets, target FK, foot contact, chain-goal scaling
// with every anchor and d, planting, FABRIK with minimal-swing rotation recovery, control joints),
// one shader invocation per (job, frame). Planting's landing points (plant_targets) are found on
// the host, one frame evaluation per contact, and uploaded with the job. A plan whose IK chains use CCD or Jacobian DLS (or that exceeds the
// shader's limits) runs on the CPU instead, and the retargeter says so through its log and notes.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "chainshift/device.h"
#include "chainshift/error.h"
#include "chainshift/retarget.h"

namespace chainshift::gpu {

struct ContextOptions {
  // Enables VK_LAYER_KHRONOS_validation through the instance's layer list and a VK_EXT_debug_utils
  // messenger that counts every warning and error (Context::validation_messages). Missing layer or
  // extension is an Error.
  bool validation = false;
  bool echo_validation = true;        // also print each validation message to stderr
  // Also called with each validation message (any thread), including those the layer reports while
  // the context destroys its device and instance, after which the context cannot be asked.
  std::function<void(const std::string&)> on_validation_message;
  bool allow_cpu_device = true;       // accept a CPU implementation (lavapipe) when no GPU exists
  std::string device_name_contains;   // consider only devices whose name contains this ("llvmpipe")
  // Take a queue family with graphics as well as compute (the preview renderer draws on the
  // retargeter's queue); by default a compute-only family is preferred.
  bool graphics = false;
  std::string pipeline_cache_path;    // read at creation, written at destruction; empty: no disk cache
  std::string application_name = "chainshift";
  // For a host that presents what it draws (chainshift view): instance and device extensions
  // besides chainshift's own (a window system's surface extensions, VK_KHR_swapchain); a hook
  // called with the new instance before a device is chosen (it makes the window's surface, which
  // the host destroys before the Context; an Error it throws fails create()); and a filter on queue
  // families: a device is taken only with a family the filter accepts (one that presents).
  std::vector<std::string> instance_extensions, device_extensions;
  std::function<void(VkInstance)> on_instance;
  std::function<bool(VkPhysicalDevice, std::uint32_t)> accept_queue_family;
};

// A host's objects, lent to chainshift. The Context never destroys them; the host keeps them alive
// until the Context (and every retargeter using it) is destroyed, and does not use `queue` from
// another thread while a retargeter runs (Vulkan requires external synchronisation of queues).
struct BorrowedDevice {
  VkInstance instance = VK_NULL_HANDLE;  // may be null; only used for diagnostics
  VkPhysicalDevice physical_device = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  std::uint32_t queue_family = 0;  // must support VK_QUEUE_COMPUTE_BIT
  VkQueue queue = VK_NULL_HANDLE;
  std::string pipeline_cache_path;  // as ContextOptions; empty: no disk cache
};

// The device, queue and pipeline cache the retargeters use. Move-only; destroying it destroys what
// it created (pipeline cache, and for an own context the device, messenger and instance) and nothing
// else. Destroy every VulkanRetargeter first.
class Context {
 public:
  // Own instance and device: headless, the first compute-capable device by preference discrete GPU >
  // integrated GPU > virtual GPU > CPU (lavapipe). Errors: no Vulkan loader or driver, "no Vulkan
  // device with a compute queue", validation requested but not installed.
  static Result<Context> create(const ContextOptions& options = {});
  // A host's device (see BorrowedDevice). Errors: null handles, a queue family without compute.
  static Result<Context> borrow(const BorrowedDevice& host);

  Context(Context&&) noexcept;
  Context& operator=(Context&&) noexcept;
  Context(const Context&) = delete;
  Context& operator=(const Context&) = delete;
  ~Context();

  VkInstance instance() const;  // null for a borrowed context whose host gave none
  VkPhysicalDevice physical_device() const;
  VkDevice device() const;
  std::uint32_t queue_family() const;
  VkQueue queue() const;
  VkPipelineCache pipeline_cache() const;
  const VkPhysicalDeviceProperties& properties() const;
  const VkPhysicalDeviceMemoryProperties& memory_properties() const;
  std::string device_name() const;
  bool owns_device() const;
  bool is_cpu_device() const;  // lavapipe / llvmpipe / SwiftShader

  // Validation messages (warnings and errors) seen so far by this context's messenger; always 0
  // without ContextOptions::validation. A borrowed context sees none (the host has its own messenger).
  int validation_message_count() const;
  std::vector<std::string> validation_messages() const;

  // Writes the pipeline cache to its path now (also done at destruction). Returns false, with the
  // reason in *error, when writing fails; no path is not a failure.
  bool save_pipeline_cache(std::string* error = nullptr) const;

  struct State;

 private:
  explicit Context(std::unique_ptr<State> state);
  std::unique_ptr<State> state_;
};

// One unit of work: frames [first_frame, first_frame + frame_count) of a dense source clip retargeted
// through plan `plan` (an add_plan index). frame_count < 0 means "to the clip's end". `source` must
// have plan.source_joints joints and stay alive during run(). `contacts` (may be null): the source
// clip's foot contacts (detect_contacts on the whole clip, as retarget_clip takes them); the chains
// with `plant` hold their feet where they landed, as retarget_clip does, on the GPU and in a CPU
// fallback alike. Alive during run() (or until collect()).
struct Job {
  int plan = 0;
  const DenseClip* source = nullptr;
  int first_frame = 0;
  int frame_count = -1;
  const std::vector<FootContact>* contacts = nullptr;
};

// A range of the host's storage buffer (created on the context's device with
// VK_BUFFER_USAGE_STORAGE_BUFFER_BIT) that receives a staged batch's outputs: for each job in order,
// each frame, each target joint, three vec4 (std430): (translation, 0), rotation (x, y, z, w),
// (scale, 0). `offset` is a multiple of minStorageBufferOffsetAlignment; `size` at least
// output_bytes(jobs), or VK_WHOLE_SIZE.
struct HostOutput {
  VkBuffer buffer = VK_NULL_HANDLE;
  VkDeviceSize offset = 0;
  VkDeviceSize size = VK_WHOLE_SIZE;
};

struct RetargeterOptions {
  // Workgroups (of 8 frames of one job on a CPU device, 64 on a GPU) per dispatch; 0: the device's limit. A batch with more
  // runs in several dispatches of the same submission.
  int max_groups_per_pass = 0;
  // Receives the messages a user must see (CPU fallback of a plan). Default: print to stderr.
  std::function<void(const std::string&)> log;
};

// What the last run() did. Times are wall-clock milliseconds: upload_ms packs jobs and frames into
// the mapped buffers and records the commands; gpu_ms runs from the submission to its fence (CPU
// fallback jobs overlap it); download_ms unpacks the outputs; cpu_ms is the CPU fallback work.
struct RunStats {
  int jobs = 0, gpu_jobs = 0, cpu_jobs = 0;
  long long gpu_frames = 0, cpu_frames = 0;
  int submissions = 0, passes = 0;
  double upload_ms = 0, gpu_ms = 0, download_ms = 0, cpu_ms = 0;
};

// The batched retargeter. Holds its pipeline (created and warmed once), the uploaded plan tables and
// persistently mapped batch buffers that grow as needed. Not thread-safe; one run at a time. Every
// fallible function returns a Result (a Vulkan failure: ErrorCode::kVulkan with its VkResult).
class VulkanRetargeter {
 public:
  // Creates the compute pipeline (through the context's pipeline cache) and warms it with one empty
  // dispatch. `context` must outlive the retargeter.
  static Result<VulkanRetargeter> create(Context& context, RetargeterOptions options = {});
  VulkanRetargeter(VulkanRetargeter&&) noexcept;
  VulkanRetargeter& operator=(VulkanRetargeter&&) noexcept;
  VulkanRetargeter(const VulkanRetargeter&) = delete;
  VulkanRetargeter& operator=(const VulkanRetargeter&) = delete;
  ~VulkanRetargeter();

  // Copies the plan and uploads its tables as they are (shaders/plan_layout.h): every setting comes
  // resolved in the plan (apply_settings), so a plan whose settings change is added again. Returns
  // the plan's index for Job::plan. Errors: a plan that fails validate(). A plan the kernel cannot
  // run (a CCD or Jacobian chain that solves, an IK chain longer than 32 nodes, a character over
  // 128 joints, a loop budget over lavapipe's per-invocation limit) is kept for the CPU: on_gpu()
  // is false and the log says why.
  Result<int> add_plan(const RetargetPlan& plan);
  // Forgets every plan (indices start at 0 again) and their tables; a long bake calls it between
  // batches so the tables do not grow without bound. An error while a staged batch awaits collect().
  Status clear_plans();
  int plan_count() const;
  bool on_gpu(int plan) const;                         // false for an unknown plan
  const std::string& fallback_reason(int plan) const;  // empty when on_gpu

  // Runs every job (GPU jobs in one submission when the buffers allow, CPU-fallback jobs on the
  // host) and returns one DenseClip per job, in job order: frame_count frames of plan.target_joints
  // local transforms at the source's times, ancestor_world = the target's W_anc. Errors: an invalid
  // job (unknown plan, null source, wrong joint count, frames out of range), found before any work.
  Result<std::vector<DenseClip>> run(const std::vector<Job>& jobs);

  // The same work recorded into a host's command buffer (embedding in a renderer's frame):
  //   stage(jobs)  validates the jobs and uploads plans, job table and source frames;
  //   record(cmd)  records the dispatches and a barrier to host reads into `cmd` (recording state,
  //                from a pool of the context's queue family: the retargeter's buffers are
  //                exclusive to it); the host submits it on a queue of that family;
  //   collect()    after the host has waited for that submission, returns the outputs (and runs
  //                the CPU-fallback jobs).
  // One staged batch at a time: stage() and run() are errors until collect(). A batch larger than one
  // submission's buffers allow is an Error here (run() splits it).
  Status stage(const std::vector<Job>& jobs);
  Status record(VkCommandBuffer command_buffer) const;
  Result<std::vector<DenseClip>> collect();
  // The same with the outputs written straight into a host's buffer (a renderer's pose buffer), no
  // read-back: collect() then returns nothing. Every job must run on the GPU (an Error otherwise).
  // record() ends with a barrier from the compute writes to every later command and host reads.
  Status stage(const std::vector<Job>& jobs, const HostOutput& output);
  // Bytes the outputs of `jobs` take in a HostOutput (layout there).
  Result<VkDeviceSize> output_bytes(const std::vector<Job>& jobs) const;

  const RunStats& last_run() const;
  // Everything said through the log (fallback reasons) since the last clear_plans(), oldest first.
  const std::vector<std::string>& notes() const;

  struct Impl;

 private:
  explicit VulkanRetargeter(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The device for DeviceOptions::choice (see chainshift/device.h): cpu, gpu (an Error when no
// Vulkan device works) or auto (a hardware GPU, else the CPU, saying why), with the pipeline cache
// at options.pipeline_cache_path.
Result<std::unique_ptr<Device>> open_device(const DeviceOptions& options);

}  // namespace chainshift::gpu
