// The Vulkan context: an own headless instance and device, or a host's borrowed ones; the debug
// messenger that counts validation messages; the pipeline cache kept on disk.
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <mutex>
#include <system_error>
#include <filesystem>

#include "chainshift/gpu.h"
#include "vk_handles.h"
#include "vulkan_loader.h"

namespace chainshift::gpu {

const char* result_name(VkResult result) {
  switch (result) {
    case VK_SUCCESS: return "VK_SUCCESS";
    case VK_NOT_READY: return "VK_NOT_READY";
    case VK_TIMEOUT: return "VK_TIMEOUT";
    case VK_INCOMPLETE: return "VK_INCOMPLETE";
    case VK_ERROR_OUT_OF_HOST_MEMORY: return "VK_ERROR_OUT_OF_HOST_MEMORY";
    case VK_ERROR_OUT_OF_DEVICE_MEMORY: return "VK_ERROR_OUT_OF_DEVICE_MEMORY";
    case VK_ERROR_INITIALIZATION_FAILED: return "VK_ERROR_INITIALIZATION_FAILED";
    case VK_ERROR_DEVICE_LOST: return "VK_ERROR_DEVICE_LOST";
    case VK_ERROR_MEMORY_MAP_FAILED: return "VK_ERROR_MEMORY_MAP_FAILED";
    case VK_ERROR_LAYER_NOT_PRESENT: return "VK_ERROR_LAYER_NOT_PRESENT";
    case VK_ERROR_EXTENSION_NOT_PRESENT: return "VK_ERROR_EXTENSION_NOT_PRESENT";
    case VK_ERROR_FEATURE_NOT_PRESENT: return "VK_ERROR_FEATURE_NOT_PRESENT";
    case VK_ERROR_INCOMPATIBLE_DRIVER: return "VK_ERROR_INCOMPATIBLE_DRIVER";
    case VK_ERROR_TOO_MANY_OBJECTS: return "VK_ERROR_TOO_MANY_OBJECTS";
    case VK_ERROR_FORMAT_NOT_SUPPORTED: return "VK_ERROR_FORMAT_NOT_SUPPORTED";
    case VK_ERROR_FRAGMENTED_POOL: return "VK_ERROR_FRAGMENTED_POOL";
    case VK_ERROR_OUT_OF_POOL_MEMORY: return "VK_ERROR_OUT_OF_POOL_MEMORY";
    default: return "VkResult error";
  }
}

namespace {

std::string format_result(const char* what, VkResult r) { return std::string(what) + ": " + result_name(r); }

// Header of VkPipelineCache data (Vulkan spec, "Pipeline Cache Header").
struct CacheHeader {
  std::uint32_t length, version, vendor, device;
  std::uint8_t uuid[VK_UUID_SIZE];
};

bool cache_matches(const std::vector<char>& data, const VkPhysicalDeviceProperties& p) {
  if (data.size() < sizeof(CacheHeader)) return false;
  CacheHeader h;
  std::memcpy(&h, data.data(), sizeof h);
  return h.length >= sizeof(CacheHeader) && h.version == VK_PIPELINE_CACHE_HEADER_VERSION_ONE &&
         h.vendor == p.vendorID && h.device == p.deviceID && std::memcmp(h.uuid, p.pipelineCacheUUID, VK_UUID_SIZE) == 0;
}

}  // namespace

struct Context::State {
  bool own = false;
  VkInstance instance = VK_NULL_HANDLE;
  VkDebugUtilsMessengerEXT messenger = VK_NULL_HANDLE;
  VkPhysicalDevice physical = VK_NULL_HANDLE;
  VkDevice device = VK_NULL_HANDLE;
  std::uint32_t family = 0;
  VkQueue queue = VK_NULL_HANDLE;
  VkPhysicalDeviceProperties properties{};
  VkPhysicalDeviceMemoryProperties memory{};
  PipelineCacheHandle cache;
  std::string cache_path;
  bool echo = true;
  std::function<void(const std::string&)> callback;

  mutable std::mutex mutex;
  int message_count = 0;
  std::vector<std::string> messages;  // the first kKeptMessages, in order
  static constexpr size_t kKeptMessages = 256;

  void record(const std::string& text) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      ++message_count;
      if (messages.size() < kKeptMessages) messages.push_back(text);
    }
    if (echo) std::fprintf(stderr, "chainshift: Vulkan validation: %s\n", text.c_str());
    if (callback) callback(text);
  }

  static VKAPI_ATTR VkBool32 VKAPI_CALL on_message(VkDebugUtilsMessageSeverityFlagBitsEXT severity,
                                                   VkDebugUtilsMessageTypeFlagsEXT,
                                                   const VkDebugUtilsMessengerCallbackDataEXT* data, void* user) {
    auto* self = static_cast<State*>(user);
    const char* level = (severity & VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT) ? "error" : "warning";
    self->record(std::string(level) + ": " + (data && data->pMessage ? data->pMessage : "(no text)"));
    return VK_FALSE;
  }

  void open_cache() {
    std::vector<char> data;
    if (!cache_path.empty()) {
      std::ifstream in(cache_path, std::ios::binary);
      if (in) data.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
      // A cache written by another driver or device is ignored, not handed to this one.
      if (!cache_matches(data, properties)) data.clear();
    }
    auto info = vk_struct<VkPipelineCacheCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_CACHE_CREATE_INFO);
    info.initialDataSize = data.size();
    info.pInitialData = data.empty() ? nullptr : data.data();
    VkPipelineCache handle = VK_NULL_HANDLE;
    check(vkCreatePipelineCache(device, &info, nullptr, &handle), "vkCreatePipelineCache");
    cache = PipelineCacheHandle(device, handle);
  }

  bool save_cache(std::string* error) const {
    if (cache_path.empty() || !cache) return true;
    size_t size = 0;
    VkResult r = vkGetPipelineCacheData(device, cache.get(), &size, nullptr);
    std::vector<char> data(size);
    if (r == VK_SUCCESS && size > 0) r = vkGetPipelineCacheData(device, cache.get(), &size, data.data());
    if (r != VK_SUCCESS) {
      if (error) *error = format_result("vkGetPipelineCacheData", r);
      return false;
    }
    // Through a temporary file and a rename, so a crash never leaves a torn cache.
    // The process id in the temporary name: two processes sharing one cache never write one file.
    const std::string tmp = cache_path + "." + std::to_string(::getpid()) + ".tmp";
    {
      std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
      out.write(data.data(), static_cast<std::streamsize>(size));
      if (!out) {
        if (error) *error = cache_path + ": cannot write the pipeline cache";
        return false;
      }
    }
    std::error_code ec;
    std::filesystem::rename(tmp, cache_path, ec);
    if (ec) {
      if (error) *error = cache_path + ": " + ec.message();
      std::filesystem::remove(tmp, ec);
      return false;
    }
    return true;
  }

  ~State() {
    if (device != VK_NULL_HANDLE && cache) {
      std::string error;
      if (!save_cache(&error)) std::fprintf(stderr, "chainshift: %s\n", error.c_str());
    }
    cache.reset();
    if (!own) return;
    if (device != VK_NULL_HANDLE) {
      vkDeviceWaitIdle(device);
      vkDestroyDevice(device, nullptr);
    }
    if (messenger != VK_NULL_HANDLE) {
      auto destroy = reinterpret_cast<PFN_vkDestroyDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(instance, "vkDestroyDebugUtilsMessengerEXT"));
      if (destroy) destroy(instance, messenger, nullptr);
    }
    if (instance != VK_NULL_HANDLE) vkDestroyInstance(instance, nullptr);
  }
};

namespace {

bool has_layer(const char* name) {
  std::uint32_t n = 0;
  if (vkEnumerateInstanceLayerProperties(&n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkLayerProperties> layers(n);
  if (vkEnumerateInstanceLayerProperties(&n, layers.data()) != VK_SUCCESS) return false;
  return std::any_of(layers.begin(), layers.begin() + n, [&](const VkLayerProperties& l) { return std::strcmp(l.layerName, name) == 0; });
}

bool has_instance_extension(const char* name, const char* layer) {
  std::uint32_t n = 0;
  if (vkEnumerateInstanceExtensionProperties(layer, &n, nullptr) != VK_SUCCESS) return false;
  std::vector<VkExtensionProperties> ext(n);
  if (vkEnumerateInstanceExtensionProperties(layer, &n, ext.data()) != VK_SUCCESS) return false;
  return std::any_of(ext.begin(), ext.begin() + n, [&](const VkExtensionProperties& e) { return std::strcmp(e.extensionName, name) == 0; });
}

int type_rank(VkPhysicalDeviceType t) {
  switch (t) {
    case VK_PHYSICAL_DEVICE_TYPE_DISCRETE_GPU: return 4;
    case VK_PHYSICAL_DEVICE_TYPE_INTEGRATED_GPU: return 3;
    case VK_PHYSICAL_DEVICE_TYPE_VIRTUAL_GPU: return 2;
    case VK_PHYSICAL_DEVICE_TYPE_CPU: return 1;
    default: return 0;
  }
}

// A queue family with compute: a compute-only one first (no graphics work to share with), else any;
// with `graphics`, one that has graphics too (a renderer on the retargeter's queue).
// `accept` (may be empty) must approve the family too.
int compute_family(VkPhysicalDevice device, bool graphics, const std::function<bool(VkPhysicalDevice, std::uint32_t)>& accept) {
  std::uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(device, &n, nullptr);
  std::vector<VkQueueFamilyProperties> families(n);
  vkGetPhysicalDeviceQueueFamilyProperties(device, &n, families.data());
  int any = -1;
  for (std::uint32_t i = 0; i < n; ++i) {
    if (!(families[i].queueFlags & VK_QUEUE_COMPUTE_BIT) || families[i].queueCount == 0) continue;
    const bool has_graphics = (families[i].queueFlags & VK_QUEUE_GRAPHICS_BIT) != 0;
    if (graphics && !has_graphics) continue;
    if (accept && !accept(device, i)) continue;
    if (!has_graphics) return static_cast<int>(i);
    if (any < 0) any = static_cast<int>(i);
  }
  return any;
}

}  // namespace

Context::Context(std::unique_ptr<State> state) : state_(std::move(state)) {}
Context::Context(Context&&) noexcept = default;
Context& Context::operator=(Context&&) noexcept = default;
Context::~Context() = default;

Result<Context> Context::create(const ContextOptions& options) {
  try {
    auto s = std::make_unique<State>();
    s->own = true;
    s->echo = options.echo_validation;
    s->callback = options.on_validation_message;
    s->cache_path = options.pipeline_cache_path;
    // No libvulkan.so.1 (it is opened at run time: vulkan_loader.cpp): say so, not VK_ERROR_INITIALIZATION_FAILED.
    if (const std::string& missing = vulkan_loader_missing(); !missing.empty()) return Error(missing, ErrorCode::kUnsupported);
    const char* kValidation = "VK_LAYER_KHRONOS_validation";
    std::vector<const char*> layers, extensions;
    if (options.validation) {
      if (!has_layer(kValidation))
        return Error("validation requested but the layer VK_LAYER_KHRONOS_validation is not installed (package vulkan-validationlayers)");
      if (!has_instance_extension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME, nullptr) &&
          !has_instance_extension(VK_EXT_DEBUG_UTILS_EXTENSION_NAME, kValidation))
        return Error("validation requested but the instance has no VK_EXT_debug_utils");
      layers.push_back(kValidation);
      extensions.push_back(VK_EXT_DEBUG_UTILS_EXTENSION_NAME);
    }
    for (const std::string& e : options.instance_extensions)
      if (std::find_if(extensions.begin(), extensions.end(), [&](const char* x) { return e == x; }) == extensions.end())
        extensions.push_back(e.c_str());
    auto app = vk_struct<VkApplicationInfo>(VK_STRUCTURE_TYPE_APPLICATION_INFO);
    app.pApplicationName = options.application_name.c_str();
    app.pEngineName = "chainshift";
    app.apiVersion = VK_API_VERSION_1_1;
    auto messenger = vk_struct<VkDebugUtilsMessengerCreateInfoEXT>(VK_STRUCTURE_TYPE_DEBUG_UTILS_MESSENGER_CREATE_INFO_EXT);
    messenger.messageSeverity = VK_DEBUG_UTILS_MESSAGE_SEVERITY_WARNING_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_SEVERITY_ERROR_BIT_EXT;
    messenger.messageType = VK_DEBUG_UTILS_MESSAGE_TYPE_GENERAL_BIT_EXT | VK_DEBUG_UTILS_MESSAGE_TYPE_VALIDATION_BIT_EXT |
                            VK_DEBUG_UTILS_MESSAGE_TYPE_PERFORMANCE_BIT_EXT;
    messenger.pfnUserCallback = &State::on_message;
    messenger.pUserData = s.get();
    auto ici = vk_struct<VkInstanceCreateInfo>(VK_STRUCTURE_TYPE_INSTANCE_CREATE_INFO);
    ici.pApplicationInfo = &app;
    ici.enabledLayerCount = static_cast<std::uint32_t>(layers.size());
    ici.ppEnabledLayerNames = layers.data();
    ici.enabledExtensionCount = static_cast<std::uint32_t>(extensions.size());
    ici.ppEnabledExtensionNames = extensions.data();
    // Chained so that instance creation and destruction are validated too.
    if (options.validation) ici.pNext = &messenger;
    VkResult r = vkCreateInstance(&ici, nullptr, &s->instance);
    if (r == VK_ERROR_INCOMPATIBLE_DRIVER || r == VK_ERROR_INITIALIZATION_FAILED)
      return Error("no Vulkan device with a compute queue (no Vulkan driver: " + format_result("vkCreateInstance", r) + ")");
    if (r != VK_SUCCESS) return Error(format_result("vkCreateInstance", r));
    if (options.validation) {
      auto create = reinterpret_cast<PFN_vkCreateDebugUtilsMessengerEXT>(
          vkGetInstanceProcAddr(s->instance, "vkCreateDebugUtilsMessengerEXT"));
      if (!create) return Error("validation requested but vkCreateDebugUtilsMessengerEXT is missing");
      r = create(s->instance, &messenger, nullptr, &s->messenger);
      if (r != VK_SUCCESS) return Error(format_result("vkCreateDebugUtilsMessengerEXT", r));
    }

    if (options.on_instance) options.on_instance(s->instance);

    std::uint32_t count = 0;
    r = vkEnumeratePhysicalDevices(s->instance, &count, nullptr);
    if (r != VK_SUCCESS && r != VK_INCOMPLETE) return Error(format_result("vkEnumeratePhysicalDevices", r));
    std::vector<VkPhysicalDevice> devices(count);
    if (count > 0) {
      r = vkEnumeratePhysicalDevices(s->instance, &count, devices.data());
      if (r != VK_SUCCESS && r != VK_INCOMPLETE) return Error(format_result("vkEnumeratePhysicalDevices", r));
    }
    int best_rank = -1, best_family = -1;
    std::string seen;
    for (VkPhysicalDevice d : devices) {
      VkPhysicalDeviceProperties p;
      vkGetPhysicalDeviceProperties(d, &p);
      seen += std::string(seen.empty() ? "" : ", ") + p.deviceName;
      const int family = compute_family(d, options.graphics, options.accept_queue_family);
      if (family < 0) continue;
      if (p.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU && !options.allow_cpu_device) continue;
      if (!options.device_name_contains.empty() && std::string(p.deviceName).find(options.device_name_contains) == std::string::npos)
        continue;
      const int rank = type_rank(p.deviceType);
      if (rank > best_rank) best_rank = rank, best_family = family, s->physical = d;
    }
    if (s->physical == VK_NULL_HANDLE)
      return Error("no Vulkan device with a compute queue" + (seen.empty() ? std::string(" (no devices)") : " among: " + seen) +
                   (options.device_name_contains.empty() ? "" : " matching '" + options.device_name_contains + "'"));
    s->family = static_cast<std::uint32_t>(best_family);
    vkGetPhysicalDeviceProperties(s->physical, &s->properties);
    vkGetPhysicalDeviceMemoryProperties(s->physical, &s->memory);

    const float priority = 1.0f;
    auto qci = vk_struct<VkDeviceQueueCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_QUEUE_CREATE_INFO);
    qci.queueFamilyIndex = s->family;
    qci.queueCount = 1;
    qci.pQueuePriorities = &priority;
    auto dci = vk_struct<VkDeviceCreateInfo>(VK_STRUCTURE_TYPE_DEVICE_CREATE_INFO);
    dci.queueCreateInfoCount = 1;
    dci.pQueueCreateInfos = &qci;
    std::vector<const char*> device_extensions;
    for (const std::string& e : options.device_extensions) device_extensions.push_back(e.c_str());
    dci.enabledExtensionCount = static_cast<std::uint32_t>(device_extensions.size());
    dci.ppEnabledExtensionNames = device_extensions.data();
    r = vkCreateDevice(s->physical, &dci, nullptr, &s->device);
    if (r != VK_SUCCESS) return Error(format_result(("vkCreateDevice on " + std::string(s->properties.deviceName)).c_str(), r));
    vkGetDeviceQueue(s->device, s->family, 0, &s->queue);
    s->open_cache();
    return Context(std::move(s));
  } catch (const Error& e) {
    return e;
  }
}

Result<Context> Context::borrow(const BorrowedDevice& host) {
  if (host.physical_device == VK_NULL_HANDLE || host.device == VK_NULL_HANDLE || host.queue == VK_NULL_HANDLE)
    return Error("borrowed Vulkan device: physical device, device and queue must not be null");
  std::uint32_t n = 0;
  vkGetPhysicalDeviceQueueFamilyProperties(host.physical_device, &n, nullptr);
  std::vector<VkQueueFamilyProperties> families(n);
  vkGetPhysicalDeviceQueueFamilyProperties(host.physical_device, &n, families.data());
  if (host.queue_family >= n || !(families[host.queue_family].queueFlags & VK_QUEUE_COMPUTE_BIT))
    return Error("borrowed Vulkan device: queue family " + std::to_string(host.queue_family) + " has no compute queue");
  try {
    auto s = std::make_unique<State>();
    s->own = false;
    s->instance = host.instance;
    s->physical = host.physical_device;
    s->device = host.device;
    s->family = host.queue_family;
    s->queue = host.queue;
    s->cache_path = host.pipeline_cache_path;
    vkGetPhysicalDeviceProperties(s->physical, &s->properties);
    vkGetPhysicalDeviceMemoryProperties(s->physical, &s->memory);
    s->open_cache();
    return Context(std::move(s));
  } catch (const Error& e) {
    return e;
  }
}

VkInstance Context::instance() const { return state_->instance; }
VkPhysicalDevice Context::physical_device() const { return state_->physical; }
VkDevice Context::device() const { return state_->device; }
std::uint32_t Context::queue_family() const { return state_->family; }
VkQueue Context::queue() const { return state_->queue; }
VkPipelineCache Context::pipeline_cache() const { return state_->cache.get(); }
const VkPhysicalDeviceProperties& Context::properties() const { return state_->properties; }
const VkPhysicalDeviceMemoryProperties& Context::memory_properties() const { return state_->memory; }
std::string Context::device_name() const { return state_->properties.deviceName; }
bool Context::owns_device() const { return state_->own; }
bool Context::is_cpu_device() const { return state_->properties.deviceType == VK_PHYSICAL_DEVICE_TYPE_CPU; }

int Context::validation_message_count() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->message_count;
}

std::vector<std::string> Context::validation_messages() const {
  std::lock_guard<std::mutex> lock(state_->mutex);
  return state_->messages;
}

bool Context::save_pipeline_cache(std::string* error) const { return state_->save_cache(error); }

// ---- MappedBuffer ----

MappedBuffer::MappedBuffer(VkDevice device, const VkPhysicalDeviceMemoryProperties& memory, const VkPhysicalDeviceLimits& limits,
                           VkDeviceSize size, VkBufferUsageFlags usage, bool prefer_device_local)
    : device_(device), size_(size), atom_(std::max<VkDeviceSize>(1, limits.nonCoherentAtomSize)) {
  if (size == 0) throw Error("MappedBuffer: zero size");
  auto info = vk_struct<VkBufferCreateInfo>(VK_STRUCTURE_TYPE_BUFFER_CREATE_INFO);
  info.size = size;
  info.usage = usage;
  info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
  VkBuffer buffer = VK_NULL_HANDLE;
  check(vkCreateBuffer(device, &info, nullptr, &buffer), "vkCreateBuffer");
  buffer_ = BufferHandle(device, buffer);
  VkMemoryRequirements req;
  vkGetBufferMemoryRequirements(device, buffer, &req);
  // Preference order: device-local + host-visible + coherent (ReBAR, unified memory), host-visible +
  // coherent, any host-visible.
  const VkMemoryPropertyFlags hv = VK_MEMORY_PROPERTY_HOST_VISIBLE_BIT, hc = VK_MEMORY_PROPERTY_HOST_COHERENT_BIT,
                              dl = VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT;
  std::vector<VkMemoryPropertyFlags> wanted;
  if (prefer_device_local) wanted.push_back(dl | hv | hc);
  wanted.push_back(hv | hc);
  wanted.push_back(hv);
  int type = -1;
  for (VkMemoryPropertyFlags w : wanted) {
    for (std::uint32_t i = 0; i < memory.memoryTypeCount && type < 0; ++i) {
      if (!(req.memoryTypeBits & (1u << i))) continue;
      if ((memory.memoryTypes[i].propertyFlags & w) != w) continue;
      // A small device-local host-visible heap (256 MiB BAR) is only worth it for small buffers.
      if ((w & dl) && memory.memoryHeaps[memory.memoryTypes[i].heapIndex].size < 4 * req.size) continue;
      type = static_cast<int>(i);
    }
    if (type >= 0) break;
  }
  if (type < 0) throw Error("no host-visible Vulkan memory type for a buffer of " + std::to_string(size) + " bytes");
  coherent_ = (memory.memoryTypes[type].propertyFlags & hc) != 0;
  auto alloc = vk_struct<VkMemoryAllocateInfo>(VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO);
  alloc.allocationSize = req.size;
  alloc.memoryTypeIndex = static_cast<std::uint32_t>(type);
  VkDeviceMemory mem = VK_NULL_HANDLE;
  check(vkAllocateMemory(device, &alloc, nullptr, &mem), ("vkAllocateMemory (" + std::to_string(req.size) + " bytes)").c_str());
  memory_ = MemoryHandle(device, mem);
  check(vkBindBufferMemory(device, buffer, mem, 0), "vkBindBufferMemory");
  check(vkMapMemory(device, mem, 0, VK_WHOLE_SIZE, 0, &mapped_), "vkMapMemory");
}

VkMappedMemoryRange MappedBuffer::range(VkDeviceSize offset, VkDeviceSize bytes) const {
  auto r = vk_struct<VkMappedMemoryRange>(VK_STRUCTURE_TYPE_MAPPED_MEMORY_RANGE);
  r.memory = memory_.get();
  r.offset = offset / atom_ * atom_;
  const VkDeviceSize end = offset + bytes;
  r.size = end >= size_ ? VK_WHOLE_SIZE : (end + atom_ - 1) / atom_ * atom_ - r.offset;
  return r;
}

void MappedBuffer::flush(VkDeviceSize offset, VkDeviceSize bytes) const {
  if (coherent_ || bytes == 0) return;
  const VkMappedMemoryRange r = range(offset, bytes);
  check(vkFlushMappedMemoryRanges(device_, 1, &r), "vkFlushMappedMemoryRanges");
}

void MappedBuffer::invalidate(VkDeviceSize offset, VkDeviceSize bytes) const {
  if (coherent_ || bytes == 0) return;
  const VkMappedMemoryRange r = range(offset, bytes);
  check(vkInvalidateMappedMemoryRanges(device_, 1, &r), "vkInvalidateMappedMemoryRanges");
}

}  // namespace chainshift::gpu
