// Embedding the Vulkan backend in a host that owns its Vulkan objects (a renderer, a game engine):
// the host creates its own VkInstance and VkDevice (here headless, compute only: lavapipe on a
// machine without a GPU), lends them to chainshift with gpu::Context::borrow, records the retarget
// into its own command buffer and reads the poses from its own storage buffer, where a skinning
// pass would read them. chainshift creates and destroys only its own objects (pipeline, its
// buffers); the host's device outlives it.
//
// Usage: example_vulkan_embedding SOURCE TARGET [--clip NAME]
// Checks the GPU poses against the CPU reference (retarget_clip): every joint's world position within
// 1e-4 of the target's height. With VK_LAYER_KHRONOS_validation installed it runs with it on, and
// any validation message fails. Exit code 0: equal; 1: a failure; 77: no Vulkan device (CTest
// counts 77 as skipped, except under CI=true).
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <string>
#include <vector>

#include <vulkan/vulkan.h>

#include "chainshift/gpu.h"
#include "chainshift/io.h"
#include "chainshift/matching.h"
#include "chainshift/retarget.h"

namespace {

constexpr int kNoDevice = 77;
constexpr float kTolerance = 1e-4f;  // of the target's height

// The host's own objects, destroyed in reverse order of creation.
struct Host {
  VkInstance instance = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  PFN_vkDestroyDebugUtilsMessengerEXT destroy_messenger = nullptr;
  VkPhysicalDevice physical_device = VK_NULL_HANDLE;
  std::uint32_t queue_family = 0;
  VkDevice device = VK_NULL_HANDLE;
  VkQueue queue = VK_NULL_HANDLE;
  VkCommandPool pool = VK_NULL_HANDLE;
  VkCommandBuffer command_buffer = VK_NULL_HANDLE;
  VkFence fence = VK_NULL_HANDLE;
  VkBuffer pose_buffer = VK_NULL_HANDLE;
  VkDeviceMemory pose_memory = VK_NULL_HANDLE;
  int validation_messages = 0;

  ~Host() { destroy(); }
  void destroy() {
    if (device) {
      vkDeviceWaitIdle(device);
      vkDestroyBuffer(device, pose_buffer, nullptr);
      vkFreeMemory(device, pose_memory, nullptr);
      vkDestroyFence(device, fence, nullptr);
      vkDestroyCommandPool(device, pool, nullptr);
      vkDestroyDevice(device, nullptr);
    }
    if (messenger) destroy_messenger(instance, messenger, nullptr);
    if (instance) vkDestroyInstance(instance, nullptr);
    device = VK_NULL_HANDLE, messenger = VK_NULL_HANDLE, instance = VK_NULL_HANDLE;
  }
};

VKAPI_ATTR VkBool32 VKAPI_CALL on_validation_message(VkDebugUtilsMessageSeverityFlagBitsEXT,
                                                     VkDebugUtilsMessageTypeFlagsEXT,
                                                     const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
  ++static_cast<Host*>(user)->validation_messages;
  std::fprintf(stderr, "validation: %s\n", data->pMessage);
  return VK_FALSE;
}

bool has_layer(const char* name) {
  std::uint32_t count = 0;
  vkEnumerateInstanceLayerProperties(&count, nullptr);
  std::vector<VkLayerProperties> layers(count);
  vkEnumerateInstanceLayerProperties(&count, layers.data());
  return std::any_of(layers.begin(), layers.end(),
                     [&](const VkLayerProperties& l) { return std::string(l.layerName) == name; });
}

// Instance (with validation when installed), the first device with a compute queue, its queue.
// Returns an empty string, or why there is no device.
std::string create_device(Host& host) {
  const char* layer = "VK_LAYER_KHRONOS_validation";
  const char* extension = VK_EXT_DEBUG_UTILS_EXTENSION_NAME;
  const bool validation = has_layer(layer);
  VkDebugUtilsMessengerCreateInfoEXT messenger_info{};
  messenger_info.sType = VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT;
  messenger_info.messageSeverity =
      VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
  messenger_info.messageType =
      VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT;
  messenger_info.pfnUserCallback = &on_validation_message;
  messenger_info.pUserData = &host;

  VkApplicationInfo app{};
  app.sType = VK_STRUCTURE_TYPE_APPLICATION_INFO;
  app.pApplicationName = "chainshift vulkan_embedding example";
  app.apiVersion = VK_API_VERSION_1_1;
  VkInstanceCreateInfo instance_info{};
  instance_info.sType = VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO;
  instance_info.pApplicationInfo = &app;
  if (validation) {
    instance_info.pNext = &messenger_info;  // also reports on vkCreateInstance / vkDestroyInstance
    instance_info.enabledLayerCount = 1;
    instance_info.ppEnabledLayerNames = &layer;
    instance_info.enabledExtensionCount = 1;
    instance_info.ppEnabledExtensionNames = &extension;
  }
  if (VkResult r = vkCreateInstance(&instance_info, nullptr, &host.instance); r != VK_SUCCESS)
    return "vkCreateInstance failed (" + std::to_string(r) + "): no Vulkan loader or driver";
  if (validation) {
    auto create_messenger = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(host.instance, "vkCreateDebugUtilsMessengerEXT"));
    host.destroy_messenger = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
        vkGetInstanceProcAddr(host.instance, "vkDestroyDebugUtilsMessengerEXT"));
    if (!create_messenger || !host.destroy_messenger ||
        create_messenger(host.instance, &messenger_info, nullptr, &host.messenger) != VK_SUCCESS)
      return "vkCreateDebugUtilsMessengerEXT failed";
  }

  std::uint32_t count = 0;
  vkEnumeratePhysicalDevices(host.instance, &count, nullptr);
  std::vector<VkPhysicalDevice> devices(count);
  vkEnumeratePhysicalDevices(host.instance, &count, devices.data());
  for (VkPhysicalDevice d : devices) {
    std::uint32_t families = 0;
    vkGetPhysicalDeviceQueueFamilyProperties(d, &families, nullptr);
    std::vector<VkQueueFamilyProperties> props(families);
    vkGetPhysicalDeviceQueueFamilyProperties(d, &families, props.data());
    for (std::uint32_t i = 0; i < families && !host.physical_device; ++i)
      if (props[i].queueFlags & VK_QUEUE_COMPUTE_BIT) host.physical_device = d, host.queue_family = i;
    if (host.physical_device) break;
  }
  if (!host.physical_device) return "no Vulkan device with a compute queue";

  const float priority = 1.0f;
  VkDeviceQueueCreateInfo queue_info{};
  queue_info.sType = VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO;
  queue_info.queueFamilyIndex = host.queue_family;
  queue_info.queueCount = 1;
  queue_info.pQueuePriorities = &priority;
  VkDeviceCreateInfo device_info{};
  device_info.sType = VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO;
  device_info.queueCreateInfoCount = 1;
  device_info.pQueueCreateInfos = &queue_info;
  if (VkResult r = vkCreateDevice(host.physical_device, &device_info, nullptr, &host.device); r != VK_SUCCESS)
    return "vkCreateDevice failed (" + std::to_string(r) + ")";
  vkGetDeviceQueue(host.device, host.queue_family, 0, &host.queue);
  return "";
}

// The host's pose buffer: a host-visible storage buffer of `bytes` (a renderer might keep it in
// device memory and copy; lavapipe has only host-visible memory).
bool create_pose_buffer(Host& host, VkDeviceSize bytes) {
  VkBufferCreateInfo buffer_info{};
  buffer_info.sType = VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO;
  buffer_info.size = bytes;
  buffer_info.usage = VK_BUFFER_USAGE_STORAGE_BUFFER_BIT;
  buffer_info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  if (vkCreateBuffer(host.device, &buffer_info, nullptr, &host.pose_buffer) != VK_SUCCESS) return false;
  VkMemoryRequirements needs;
  vkGetBufferMemoryRequirements(host.device, host.pose_buffer, &needs);
  VkPhysicalDeviceMemoryProperties memory;
  vkGetPhysicalDeviceMemoryProperties(host.physical_device, &memory);
  const VkMemoryPropertyFlags want = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT | VK_MEMORY_PROPERTY_HOST_COHERENT_BIT;
  std::uint32_t type = memory.memoryTypeCount;
  for (std::uint32_t i = 0; i < memory.memoryTypeCount && type == memory.memoryTypeCount; ++i)
    if ((needs.memoryTypeBits & (1u << i)) && (memory.memoryTypes[i].propertyFlags & want) == want) type = i;
  if (type == memory.memoryTypeCount) return false;
  VkMemoryAllocateInfo allocate{};
  allocate.sType = VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO;
  allocate.allocationSize = needs.size;
  allocate.memoryTypeIndex = type;
  return vkAllocateMemory(host.device, &allocate, nullptr, &host.pose_memory) == VK_SUCCESS &&
         vkBindBufferMemory(host.device, host.pose_buffer, host.pose_memory, 0) == VK_SUCCESS;
}

bool create_command_buffer(Host& host) {
  VkCommandPoolCreateInfo pool_info{};
  pool_info.sType = VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO;
  pool_info.queueFamilyIndex = host.queue_family;
  VkCommandBufferAllocateInfo allocate{};
  allocate.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO;
  allocate.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
  allocate.commandBufferCount = 1;
  VkFenceCreateInfo fence_info{};
  fence_info.sType = VK_STRUCTURE_TYPE_FENCE_CREATE_INFO;
  if (vkCreateCommandPool(host.device, &pool_info, nullptr, &host.pool) != VK_SUCCESS) return false;
  allocate.commandPool = host.pool;
  return vkAllocateCommandBuffers(host.device, &allocate, &host.command_buffer) == VK_SUCCESS &&
         vkCreateFence(host.device, &fence_info, nullptr, &host.fence) == VK_SUCCESS;
}

// Largest world-position difference between two dense clips of `skeleton`, in heights.
float largest_difference(const chainshift::Skeleton& skeleton, const chainshift::DenseClip& a,
                         const chainshift::DenseClip& b) {
  const std::vector<glm::mat4> wa = chainshift::world_transforms(skeleton, a),
                               wb = chainshift::world_transforms(skeleton, b);
  float worst = 0.0f;
  for (size_t k = 0; k < wa.size(); ++k) {
    const float d = glm::length(glm::vec3(wa[k][3]) - glm::vec3(wb[k][3]));
    worst = std::isfinite(d) ? std::max(worst, d) : INFINITY;
  }
  return worst / chainshift::rest_height(skeleton);
}

}  // namespace

int run(int argc, char** argv);

int main(int argc, char** argv) {
  try {
    return run(argc, argv);
  } catch (const chainshift::Error& e) {
    std::fprintf(stderr, "example_vulkan_embedding: %s\n", e.what());
    return 1;
  }
}

int run(int argc, char** argv) {
  using namespace chainshift;
  std::string clip_name;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (std::string(argv[i]) == "--clip" && i + 1 < argc)
      clip_name = argv[++i];
    else
      files.emplace_back(argv[i]);
  }
  if (files.size() != 2) {
    std::fprintf(stderr, "usage: example_vulkan_embedding SOURCE TARGET [--clip NAME]\n");
    return 2;
  }
  auto source = io::load_character(files[0]);
  auto target = io::load_character(files[1]);
  if (!source || !target) {
    std::fprintf(stderr, "example_vulkan_embedding: %s\n", (!source ? source.error() : target.error()).what());
    return 1;
  }
  const Character& s = source.value();
  const Character& t = target.value();
  const int clip_index = s.find_clip(clip_name);
  if (clip_index < 0) {
    std::fprintf(stderr, "example_vulkan_embedding: %s has no clip '%s'\n", files[0].c_str(), clip_name.c_str());
    return 1;
  }
  const Clip& clip = s.clips[clip_index];
  // Every fallible call returns a Result; take() gives its value or throws its Error (caught below).
  const Rig source_rig = make_rig(s).take();
  const Rig target_rig = make_rig(t).take();
  const RetargetSettings settings;
  const RetargetPlan plan = compile_plan(source_rig, target_rig, match_chains(source_rig, target_rig), settings, &clip).take();
  const DenseClip frames = sample_dense(s.skeleton, clip);

  // ---- the host's Vulkan objects ----
  Host host;
  if (const std::string why = create_device(host); !why.empty()) {
    std::fprintf(stderr, "example_vulkan_embedding: %s\n", why.c_str());
    return kNoDevice;
  }
  VkPhysicalDeviceProperties properties;
  vkGetPhysicalDeviceProperties(host.physical_device, &properties);
  std::printf("host device: %s (validation layer %s)\n", properties.deviceName,
              host.messenger ? "on" : "not installed");

  float difference = INFINITY;
  {
    // ---- lend them to chainshift ----
    auto borrowed =
        gpu::Context::borrow({host.instance, host.physical_device, host.device, host.queue_family, host.queue, ""});
    if (!borrowed) {
      std::fprintf(stderr, "example_vulkan_embedding: %s\n", borrowed.error().what());
      return 1;
    }
    gpu::Context context = std::move(borrowed).take();
    gpu::VulkanRetargeter retargeter = gpu::VulkanRetargeter::create(context).take();
    const int plan_id = retargeter.add_plan(plan).take();  // the plan's tables as they are
    if (!retargeter.on_gpu(plan_id)) {
      std::fprintf(stderr, "example_vulkan_embedding: the plan runs on the CPU: %s\n",
                   retargeter.fallback_reason(plan_id).c_str());
      return 1;
    }
    const std::vector<gpu::Job> jobs = {{plan_id, &frames, 0, -1}};
    const VkDeviceSize bytes = retargeter.output_bytes(jobs).take();
    if (!create_pose_buffer(host, bytes) || !create_command_buffer(host)) {
      std::fprintf(stderr, "example_vulkan_embedding: creating the host's buffer or command buffer failed\n");
      return 1;
    }

    // ---- one frame of the host's renderer: record chainshift's work into its command buffer ----
    retargeter.stage(jobs, {host.pose_buffer, 0, bytes}).take();  // plans, jobs and source frames uploaded
    VkCommandBufferBeginInfo begin{};
    begin.sType = VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO;
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    vkBeginCommandBuffer(host.command_buffer, &begin);
    retargeter.record(host.command_buffer).take();  // dispatches, then a barrier to later commands and host reads
    // ... the host's skinning pass would be recorded here, reading pose_buffer ...
    vkEndCommandBuffer(host.command_buffer);
    VkSubmitInfo submit{};
    submit.sType = VK_STRUCTURE_TYPE_SUBMIT_INFO;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &host.command_buffer;
    const auto submitted = std::chrono::steady_clock::now();
    if (vkQueueSubmit(host.queue, 1, &submit, host.fence) != VK_SUCCESS ||
        vkWaitForFences(host.device, 1, &host.fence, VK_TRUE, UINT64_MAX) != VK_SUCCESS) {
      std::fprintf(stderr, "example_vulkan_embedding: vkQueueSubmit or vkWaitForFences failed\n");
      return 1;
    }
    const double gpu_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - submitted).count();
    retargeter.collect().take();  // ends the staged batch; the outputs are in the host's buffer, not returned

    // ---- read the poses from the host's own buffer: per frame and joint three vec4 ----
    // (translation, 0), rotation (x, y, z, w), (scale, 0)
    DenseClip gpu_out;
    gpu_out.frames = frames.frames;
    gpu_out.joints = plan.target_joints;
    gpu_out.times = frames.times;
    gpu_out.ancestor_world.assign(static_cast<size_t>(frames.frames), plan.target_ancestor[0]);
    gpu_out.local.resize(static_cast<size_t>(frames.frames) * plan.target_joints);
    void* mapped = nullptr;
    if (vkMapMemory(host.device, host.pose_memory, 0, VK_WHOLE_SIZE, 0, &mapped) != VK_SUCCESS) return 1;
    const float* v = static_cast<const float*>(mapped);
    for (Transform& x : gpu_out.local) {
      x.translation = glm::vec3(v[0], v[1], v[2]);
      x.rotation = glm::quat(v[7], v[4], v[5], v[6]);
      x.scale = glm::vec3(v[8], v[9], v[10]);
      v += 12;
    }
    vkUnmapMemory(host.device, host.pose_memory);

    // ---- the CPU reference on the same frames ----
    const DenseClip cpu_out = retarget_clip(plan, frames).take();
    difference = largest_difference(t.skeleton, cpu_out, gpu_out);
    std::printf(
        "%s (clip '%s', %d frames) -> %s: %d joints, submit to fence %.2f ms; largest GPU-CPU difference %.2e of height\n",
        files[0].c_str(), clip.name.c_str(), frames.frames, files[1].c_str(), plan.target_joints, gpu_ms, difference);
  }  // chainshift's retargeter and context go first; the host's objects stay valid

  if (vkDeviceWaitIdle(host.device) != VK_SUCCESS) return 1;
  host.destroy();  // the validation layer reports any object left alive here
  if (host.validation_messages > 0) {
    std::fprintf(stderr, "example_vulkan_embedding: FAILED: %d validation messages\n", host.validation_messages);
    return 1;
  }
  if (!(difference <= kTolerance)) {
    std::fprintf(stderr, "example_vulkan_embedding: FAILED: %.2e of height > %.0e\n", difference, kTolerance);
    return 1;
  }
  std::printf("example_vulkan_embedding: ok (within %.0e of height)\n", kTolerance);
  return 0;
}
