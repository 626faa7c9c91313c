// Move-only owners for Vulkan device objects, and the VkResult check that turns a failure into an
// Error naming the call. Create/destroy come in pairs: an owner that holds a handle destroys it,
// so an exception between creation and hand-over leaks nothing.
#pragma once

#include <cstddef>
#include <string>
#include <utility>

#include <vulkan/vulkan.h>

#include "chainshift/error.h"

namespace chainshift::gpu {

const char* result_name(VkResult result);

// A zeroed Vulkan struct with its sType set.
template <class T>
T vk_struct(VkStructureType type) {
  T s{};
  s.sType = type;
  return s;
}

// Throws Error("<what>: VK_ERROR_...") unless result is VK_SUCCESS.
inline void check(VkResult result, const char* what) {
  if (result != VK_SUCCESS) throw Error(std::string(what) + ": " + result_name(result), ErrorCode::kVulkan, result);
}

// A device-owned handle with its destroy function (vkDestroyBuffer, vkFreeMemory, ...).
template <class Handle, void (*Destroy)(VkDevice, Handle, const VkAllocationCallbacks*)>
class DeviceObject {
 public:
  DeviceObject() = default;
  DeviceObject(VkDevice device, Handle handle) : device_(device), handle_(handle) {}
  DeviceObject(DeviceObject&& other) noexcept
      : device_(std::exchange(other.device_, VK_NULL_HANDLE)), handle_(std::exchange(other.handle_, VK_NULL_HANDLE)) {}
  DeviceObject& operator=(DeviceObject&& other) noexcept {
    if (this != &other) {
      reset();
      device_ = std::exchange(other.device_, VK_NULL_HANDLE);
      handle_ = std::exchange(other.handle_, VK_NULL_HANDLE);
    }
    return *this;
  }
  DeviceObject(const DeviceObject&) = delete;
  DeviceObject& operator=(const DeviceObject&) = delete;
  ~DeviceObject() { reset(); }

  void reset() {
    if (handle_ != VK_NULL_HANDLE) Destroy(device_, handle_, nullptr);
    handle_ = VK_NULL_HANDLE;
  }
  Handle get() const { return handle_; }
  explicit operator bool() const { return handle_ != VK_NULL_HANDLE; }

 private:
  VkDevice device_ = VK_NULL_HANDLE;
  Handle handle_ = VK_NULL_HANDLE;
};

using BufferHandle = DeviceObject<VkBuffer, vkDestroyBuffer>;
using BufferViewHandle = DeviceObject<VkBufferView, vkDestroyBufferView>;
using MemoryHandle = DeviceObject<VkDeviceMemory, vkFreeMemory>;
using ShaderModuleHandle = DeviceObject<VkShaderModule, vkDestroyShaderModule>;
using PipelineHandle = DeviceObject<VkPipeline, vkDestroyPipeline>;
using PipelineLayoutHandle = DeviceObject<VkPipelineLayout, vkDestroyPipelineLayout>;
using DescriptorSetLayoutHandle = DeviceObject<VkDescriptorSetLayout, vkDestroyDescriptorSetLayout>;
using DescriptorPoolHandle = DeviceObject<VkDescriptorPool, vkDestroyDescriptorPool>;
using CommandPoolHandle = DeviceObject<VkCommandPool, vkDestroyCommandPool>;
using FenceHandle = DeviceObject<VkFence, vkDestroyFence>;
using PipelineCacheHandle = DeviceObject<VkPipelineCache, vkDestroyPipelineCache>;

// A storage buffer in host-visible memory, mapped for its whole life (lavapipe has no other heap;
// on a discrete GPU device-local host-visible memory is taken when it exists).
class MappedBuffer {
 public:
  MappedBuffer() = default;
  // Throws Error when no host-visible memory type fits or allocation fails; nothing is left behind.
  MappedBuffer(VkDevice device, const VkPhysicalDeviceMemoryProperties& memory, const VkPhysicalDeviceLimits& limits,
               VkDeviceSize size, VkBufferUsageFlags usage, bool prefer_device_local);
  MappedBuffer(MappedBuffer&& other) noexcept { *this = std::move(other); }
  MappedBuffer& operator=(MappedBuffer&& other) noexcept {
    if (this != &other) {
      buffer_ = std::move(other.buffer_);  // the old buffer goes before the old memory
      memory_ = std::move(other.memory_);  // vkFreeMemory unmaps implicitly
      device_ = std::exchange(other.device_, VK_NULL_HANDLE);
      size_ = std::exchange(other.size_, 0);
      atom_ = std::exchange(other.atom_, 1);
      coherent_ = std::exchange(other.coherent_, true);
      mapped_ = std::exchange(other.mapped_, nullptr);
    }
    return *this;
  }
  MappedBuffer(const MappedBuffer&) = delete;
  MappedBuffer& operator=(const MappedBuffer&) = delete;
  ~MappedBuffer() = default;

  VkBuffer buffer() const { return buffer_.get(); }
  VkDeviceSize size() const { return size_; }
  void* data() const { return mapped_; }
  explicit operator bool() const { return static_cast<bool>(buffer_); }
  // Makes host writes visible to the device / device writes visible to the host (no-ops on coherent
  // memory; otherwise rounded out to nonCoherentAtomSize).
  void flush(VkDeviceSize offset, VkDeviceSize bytes) const;
  void invalidate(VkDeviceSize offset, VkDeviceSize bytes) const;

 private:
  VkMappedMemoryRange range(VkDeviceSize offset, VkDeviceSize bytes) const;
  VkDevice device_ = VK_NULL_HANDLE;
  // Declared memory first: the buffer is destroyed before its memory is freed.
  MemoryHandle memory_;
  BufferHandle buffer_;
  VkDeviceSize size_ = 0;
  VkDeviceSize atom_ = 1;
  bool coherent_ = true;
  void* mapped_ = nullptr;
};

}  // namespace chainshift::gpu
