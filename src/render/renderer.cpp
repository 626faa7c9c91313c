// The offscreen renderer: one render pass (MSAA colour and depth, resolved to a single-sample sRGB
// image), a compute pass before it that turns each drawn pose into the joint palette, and a copy of
// the resolved image into a host-visible buffer. Layouts shared with the shaders: render_layout.h.
#include <algorithm>
#include <cmath>
#include <cstring>
#include <map>

#include <stb_image.h>

#include "chainshift/render.h"
#include "render_layout.h"
#include "vk_handles.h"

// Generated from shaders/render/* (cmake/render.cmake).
#include "flat_frag_spv.h"
#include "grid_vert_spv.h"
#include "mesh_frag_spv.h"
#include "mesh_vert_spv.h"
#include "pose_palette_comp_spv.h"
#include "stick_frag_spv.h"
#include "stick_vert_spv.h"

namespace chainshift::render {

using gpu::BufferHandle;
using gpu::check;
using gpu::CommandPoolHandle;
using gpu::DescriptorPoolHandle;
using gpu::DescriptorSetLayoutHandle;
using gpu::FenceHandle;
using gpu::MappedBuffer;
using gpu::MemoryHandle;
using gpu::PipelineHandle;
using gpu::PipelineLayoutHandle;
using gpu::ShaderModuleHandle;
using gpu::vk_struct;

namespace {

using ImageHandle = gpu::DeviceObject<VkImage, vkDestroyImage>;
using ImageViewHandle = gpu::DeviceObject<VkImageView, vkDestroyImageView>;
using SamplerHandle = gpu::DeviceObject<VkSampler, vkDestroySampler>;
using RenderPassHandle = gpu::DeviceObject<VkRenderPass, vkDestroyRenderPass>;
using FramebufferHandle = gpu::DeviceObject<VkFramebuffer, vkDestroyFramebuffer>;

constexpr int kMaxJoints = 256;  // pose_palette.comp's local array
constexpr VkDeviceSize kPoseBytesPerJoint = RENDER_POSE_VEC4S_PER_JOINT * 16;
constexpr VkDeviceSize kPaletteBytesPerJoint = RENDER_PALETTE_MAT4S_PER_JOINT * 64;

struct MeshVertex {
  glm::vec3 position;
  glm::vec3 normal;
  glm::vec2 uv;
  glm::uvec4 joints;
  glm::vec4 weights;
};
static_assert(sizeof(MeshVertex) == 64);

struct StickVertex {
  glm::uvec2 bone;
  glm::vec2 corner;
};

struct GridVertex {
  glm::vec3 position;
  glm::vec4 color;
};

struct MeshPush {
  glm::mat4 view_proj;
  glm::vec4 base_color;
  glm::vec4 light_dir;
};

struct StickPush {
  glm::mat4 view_proj;
  glm::vec4 color;
  glm::vec4 viewport_width;
};

struct PalettePush {
  glm::mat4 ancestor_world;
  std::uint32_t pose_base;
  std::uint32_t joint_count;
};

// An image with its memory and view.
struct GpuImage {
  MemoryHandle memory;  // declared first: destroyed after the image
  ImageHandle image;
  ImageViewHandle view;
};

struct Primitive {
  MappedBuffer vertices, indices;
  std::uint32_t index_count = 0;
  glm::vec4 base_color{1.0f};
  int texture = -1;  // -1: the white texture
  VkDescriptorSet set = VK_NULL_HANDLE;
};

struct CharacterData {
  int joints = 0;
  glm::mat4 ancestor_world{1.0f};
  MappedBuffer table, palette, poses, sticks;
  int pose_slots = 0;
  std::uint32_t stick_vertices = 0;
  std::vector<Primitive> primitives;
  std::vector<GpuImage> textures;
  DescriptorPoolHandle pool;
  VkDescriptorSet palette_set = VK_NULL_HANDLE;  // compute: poses, table, palette
  VkDescriptorSet stick_set = VK_NULL_HANDLE;    // graphics: palette + the white texture
};

VkSampleCountFlagBits pick_samples(const VkPhysicalDeviceLimits& limits, int wanted) {
  const VkSampleCountFlags ok = limits.framebufferColorSampleCounts & limits.framebufferDepthSampleCounts;
  for (int s = std::max(1, std::min(wanted, 8)); s > 1; s /= 2)
    if (ok & static_cast<VkSampleCountFlags>(s)) return static_cast<VkSampleCountFlagBits>(s);
  return VK_SAMPLE_COUNT_1_BIT;
}

int memory_type(const VkPhysicalDeviceMemoryProperties& memory, std::uint32_t bits, VkMemoryPropertyFlags wanted) {
  for (std::uint32_t i = 0; i < memory.memoryTypeCount; ++i)
    if ((bits & (1u << i)) && (memory.memoryTypes[i].propertyFlags & wanted) == wanted) return static_cast<int>(i);
  return -1;
}

ShaderModuleHandle shader_module(VkDevice device, std::span<const std::uint32_t> code) {
  auto info = vk_struct<VkShaderModuleCreateInfo>(VK_STRUCTURE_TYPE_SHADER_MODULE_CREATE_INFO);
  info.codeSize = code.size_bytes();
  info.pCode = code.data();
  VkShaderModule module = VK_NULL_HANDLE;
  check(vkCreateShaderModule(device, &info, nullptr, &module), "vkCreateShaderModule");
  return ShaderModuleHandle(device, module);
}

}  // namespace

struct Renderer::Impl {
  gpu::Context* context = nullptr;
  VkDevice device = VK_NULL_HANDLE;
  RendererOptions options;
  VkSampleCountFlagBits samples = VK_SAMPLE_COUNT_1_BIT;
  VkFormat depth_format = VK_FORMAT_D32_SFLOAT;

  // Declaration order is destruction order reversed: handles used by others come first.
  CommandPoolHandle command_pool;
  FenceHandle fence;
  RenderPassHandle render_pass;
  GpuImage color_msaa, depth, resolved;
  FramebufferHandle framebuffer;
  MappedBuffer readback, grid;
  SamplerHandle sampler;
  GpuImage white;
  DescriptorSetLayoutHandle palette_layout, draw_layout;
  PipelineLayoutHandle palette_pipeline_layout, mesh_pipeline_layout, stick_pipeline_layout, grid_pipeline_layout;
  PipelineHandle palette_pipeline, mesh_pipeline, stick_pipeline, stick_overlay_pipeline, grid_pipeline;
  std::vector<std::unique_ptr<CharacterData>> characters;

  MappedBuffer buffer(VkDeviceSize size, VkBufferUsageFlags usage) const {
    return MappedBuffer(device, context->memory_properties(), context->properties().limits, std::max<VkDeviceSize>(size, 16),
                        usage, true);
  }

  GpuImage image(VkFormat format, VkImageUsageFlags usage, VkSampleCountFlagBits image_samples, VkImageAspectFlags aspect,
                 int w, int h) const {
    GpuImage out;
    auto info = vk_struct<VkImageCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_CREATE_INFO);
    info.imageType = VK_IMAGE_TYPE_2D;
    info.format = format;
    info.extent = {static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h), 1};
    info.mipLevels = 1;
    info.arrayLayers = 1;
    info.samples = image_samples;
    info.tiling = VK_IMAGE_TILING_OPTIMAL;
    info.usage = usage;
    info.sharingMode = VK_SHARING_MODE_EXCLUSIVE;
    info.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    VkImage handle = VK_NULL_HANDLE;
    check(vkCreateImage(device, &info, nullptr, &handle), "vkCreateImage");
    out.image = ImageHandle(device, handle);
    VkMemoryRequirements req;
    vkGetImageMemoryRequirements(device, handle, &req);
    int type = memory_type(context->memory_properties(), req.memoryTypeBits, VK_MEMORY_PROPERTY_DEVICE_LOCAL_BIT);
    if (type < 0) type = memory_type(context->memory_properties(), req.memoryTypeBits, 0);
    if (type < 0) throw Error("no memory type for an image", ErrorCode::kVulkan);
    auto alloc = vk_struct<VkMemoryAllocateInfo>(VK_STRUCTURE_TYPE_MEMORY_ALLOCATE_INFO);
    alloc.allocationSize = req.size;
    alloc.memoryTypeIndex = static_cast<std::uint32_t>(type);
    VkDeviceMemory memory = VK_NULL_HANDLE;
    check(vkAllocateMemory(device, &alloc, nullptr, &memory), "vkAllocateMemory");
    out.memory = MemoryHandle(device, memory);
    check(vkBindImageMemory(device, handle, memory, 0), "vkBindImageMemory");
    auto view = vk_struct<VkImageViewCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO);
    view.image = handle;
    view.viewType = VK_IMAGE_VIEW_TYPE_2D;
    view.format = format;
    view.subresourceRange = {aspect, 0, 1, 0, 1};
    VkImageView view_handle = VK_NULL_HANDLE;
    check(vkCreateImageView(device, &view, nullptr, &view_handle), "vkCreateImageView");
    out.view = ImageViewHandle(device, view_handle);
    return out;
  }

  // One-time commands on the context's queue, waited for.
  template <class F>
  void submit_now(F&& record) const {
    auto alloc = vk_struct<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
    alloc.commandPool = command_pool.get();
    alloc.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    alloc.commandBufferCount = 1;
    VkCommandBuffer cmd = VK_NULL_HANDLE;
    check(vkAllocateCommandBuffers(device, &alloc, &cmd), "vkAllocateCommandBuffers");
    struct Free {
      VkDevice d;
      VkCommandPool p;
      VkCommandBuffer c;
      ~Free() { vkFreeCommandBuffers(d, p, 1, &c); }
    } free_later{device, command_pool.get(), cmd};
    auto begin = vk_struct<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd, &begin), "vkBeginCommandBuffer");
    record(cmd);
    check(vkEndCommandBuffer(cmd), "vkEndCommandBuffer");
    VkFence f = fence.get();
    check(vkResetFences(device, 1, &f), "vkResetFences");
    auto submit = vk_struct<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd;
    check(vkQueueSubmit(context->queue(), 1, &submit, f), "vkQueueSubmit");
    check(vkWaitForFences(device, 1, &f, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  }

  static void transition(VkCommandBuffer cmd, VkImage image, VkImageLayout from, VkImageLayout to, VkAccessFlags src_access,
                         VkAccessFlags dst_access, VkPipelineStageFlags src_stage, VkPipelineStageFlags dst_stage) {
    auto barrier = vk_struct<VkImageMemoryBarrier>(VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER);
    barrier.srcAccessMask = src_access;
    barrier.dstAccessMask = dst_access;
    barrier.oldLayout = from;
    barrier.newLayout = to;
    barrier.srcQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    barrier.image = image;
    barrier.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd, src_stage, dst_stage, 0, 0, nullptr, 0, nullptr, 1, &barrier);
  }

  // A sampled RGBA8 sRGB texture from pixels.
  GpuImage texture(const std::uint8_t* rgba, int w, int h) const {
    GpuImage t = image(VK_FORMAT_R8G8B8A8_SRGB, VK_IMAGE_USAGE_SAMPLED_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT, VK_SAMPLE_COUNT_1_BIT,
                       VK_IMAGE_ASPECT_COLOR_BIT, w, h);
    MappedBuffer staging = buffer(static_cast<VkDeviceSize>(w) * h * 4, VK_BUFFER_USAGE_TRANSFER_SRC_BIT);
    std::memcpy(staging.data(), rgba, static_cast<size_t>(w) * h * 4);
    staging.flush(0, VK_WHOLE_SIZE);
    submit_now([&](VkCommandBuffer cmd) {
      transition(cmd, t.image.get(), VK_IMAGE_LAYOUT_UNDEFINED, VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 0, VK_ACCESS_TRANSFER_WRITE_BIT,
                 VK_PIPELINE_STAGE_TOP_OF_PIPE_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT);
      VkBufferImageCopy region{};
      region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.imageExtent = {static_cast<std::uint32_t>(w), static_cast<std::uint32_t>(h), 1};
      vkCmdCopyBufferToImage(cmd, staging.buffer(), t.image.get(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, 1, &region);
      transition(cmd, t.image.get(), VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL,
                 VK_ACCESS_TRANSFER_WRITE_BIT, VK_ACCESS_SHADER_READ_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT,
                 VK_PIPELINE_STAGE_FRAGMENT_SHADER_BIT);
    });
    return t;
  }

  DescriptorSetLayoutHandle set_layout(const std::vector<VkDescriptorSetLayoutBinding>& bindings) const {
    auto info = vk_struct<VkDescriptorSetLayoutCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_LAYOUT_CREATE_INFO);
    info.bindingCount = static_cast<std::uint32_t>(bindings.size());
    info.pBindings = bindings.data();
    VkDescriptorSetLayout layout = VK_NULL_HANDLE;
    check(vkCreateDescriptorSetLayout(device, &info, nullptr, &layout), "vkCreateDescriptorSetLayout");
    return DescriptorSetLayoutHandle(device, layout);
  }

  PipelineLayoutHandle pipeline_layout(VkDescriptorSetLayout set, VkShaderStageFlags stages, std::uint32_t push_bytes) const {
    VkPushConstantRange range{stages, 0, push_bytes};
    auto info = vk_struct<VkPipelineLayoutCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_LAYOUT_CREATE_INFO);
    info.setLayoutCount = set ? 1 : 0;
    info.pSetLayouts = &set;
    info.pushConstantRangeCount = 1;
    info.pPushConstantRanges = &range;
    VkPipelineLayout layout = VK_NULL_HANDLE;
    check(vkCreatePipelineLayout(device, &info, nullptr, &layout), "vkCreatePipelineLayout");
    return PipelineLayoutHandle(device, layout);
  }

  struct GraphicsDesc {
    std::span<const std::uint32_t> vert, frag;
    VkPipelineLayout layout;
    std::vector<VkVertexInputAttributeDescription> attributes;
    std::uint32_t stride;
    VkPrimitiveTopology topology;
    bool depth_test, depth_write;
  };

  PipelineHandle graphics_pipeline(const GraphicsDesc& d) const {
    ShaderModuleHandle vs = shader_module(device, d.vert), fs = shader_module(device, d.frag);
    VkPipelineShaderStageCreateInfo stages[2];
    for (auto& s : stages) s = vk_struct<VkPipelineShaderStageCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO);
    stages[0].stage = VK_SHADER_STAGE_VERTEX_BIT;
    stages[0].module = vs.get();
    stages[0].pName = "main";
    stages[1].stage = VK_SHADER_STAGE_FRAGMENT_BIT;
    stages[1].module = fs.get();
    stages[1].pName = "main";
    VkVertexInputBindingDescription binding{0, d.stride, VK_VERTEX_INPUT_RATE_VERTEX};
    auto vertex_input = vk_struct<VkPipelineVertexInputStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_VERTEX_INPUT_STATE_CREATE_INFO);
    vertex_input.vertexBindingDescriptionCount = 1;
    vertex_input.pVertexBindingDescriptions = &binding;
    vertex_input.vertexAttributeDescriptionCount = static_cast<std::uint32_t>(d.attributes.size());
    vertex_input.pVertexAttributeDescriptions = d.attributes.data();
    auto assembly = vk_struct<VkPipelineInputAssemblyStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_INPUT_ASSEMBLY_STATE_CREATE_INFO);
    assembly.topology = d.topology;
    VkViewport viewport{0, 0, static_cast<float>(options.width), static_cast<float>(options.height), 0, 1};
    VkRect2D scissor{{0, 0}, {static_cast<std::uint32_t>(options.width), static_cast<std::uint32_t>(options.height)}};
    auto viewport_state = vk_struct<VkPipelineViewportStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_VIEWPORT_STATE_CREATE_INFO);
    viewport_state.viewportCount = 1;
    viewport_state.pViewports = &viewport;
    viewport_state.scissorCount = 1;
    viewport_state.pScissors = &scissor;
    auto raster = vk_struct<VkPipelineRasterizationStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_RASTERIZATION_STATE_CREATE_INFO);
    raster.polygonMode = VK_POLYGON_MODE_FILL;
    raster.cullMode = VK_CULL_MODE_NONE;
    raster.frontFace = VK_FRONT_FACE_COUNTER_CLOCKWISE;
    raster.lineWidth = 1.0f;
    auto multisample = vk_struct<VkPipelineMultisampleStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_MULTISAMPLE_STATE_CREATE_INFO);
    multisample.rasterizationSamples = samples;
    auto depth_state = vk_struct<VkPipelineDepthStencilStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_DEPTH_STENCIL_STATE_CREATE_INFO);
    depth_state.depthTestEnable = d.depth_test;
    depth_state.depthWriteEnable = d.depth_write;
    depth_state.depthCompareOp = VK_COMPARE_OP_LESS_OR_EQUAL;
    VkPipelineColorBlendAttachmentState blend_attachment{};
    blend_attachment.colorWriteMask = VK_COLOR_COMPONENT_R_BIT | VK_COLOR_COMPONENT_G_BIT | VK_COLOR_COMPONENT_B_BIT | VK_COLOR_COMPONENT_A_BIT;
    auto blend = vk_struct<VkPipelineColorBlendStateCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_COLOR_BLEND_STATE_CREATE_INFO);
    blend.attachmentCount = 1;
    blend.pAttachments = &blend_attachment;
    auto info = vk_struct<VkGraphicsPipelineCreateInfo>(VK_STRUCTURE_TYPE_GRAPHICS_PIPELINE_CREATE_INFO);
    info.stageCount = 2;
    info.pStages = stages;
    info.pVertexInputState = &vertex_input;
    info.pInputAssemblyState = &assembly;
    info.pViewportState = &viewport_state;
    info.pRasterizationState = &raster;
    info.pMultisampleState = &multisample;
    info.pDepthStencilState = &depth_state;
    info.pColorBlendState = &blend;
    info.layout = d.layout;
    info.renderPass = render_pass.get();
    VkPipeline pipeline = VK_NULL_HANDLE;
    check(vkCreateGraphicsPipelines(device, context->pipeline_cache(), 1, &info, nullptr, &pipeline), "vkCreateGraphicsPipelines");
    return PipelineHandle(device, pipeline);
  }

  void create_targets() {
    const VkPhysicalDevice physical = context->physical_device();
    VkFormatProperties props;
    vkGetPhysicalDeviceFormatProperties(physical, VK_FORMAT_D32_SFLOAT, &props);
    if (!(props.optimalTilingFeatures & VK_FORMAT_FEATURE_DEPTH_STENCIL_ATTACHMENT_BIT)) depth_format = VK_FORMAT_D16_UNORM;
    const VkFormat color = options.format;
    const bool msaa = samples != VK_SAMPLE_COUNT_1_BIT;
    resolved = image(color, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_SRC_BIT, VK_SAMPLE_COUNT_1_BIT,
                     VK_IMAGE_ASPECT_COLOR_BIT, options.width, options.height);
    if (msaa)
      color_msaa = image(color, VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT, samples,
                         VK_IMAGE_ASPECT_COLOR_BIT, options.width, options.height);
    depth = image(depth_format, VK_IMAGE_USAGE_DEPTH_STENCIL_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSIENT_ATTACHMENT_BIT, samples,
                  VK_IMAGE_ASPECT_DEPTH_BIT, options.width, options.height);

    std::vector<VkAttachmentDescription> attachments;
    VkAttachmentDescription a{};
    a.format = color;
    a.samples = samples;
    a.loadOp = VK_ATTACHMENT_LOAD_OP_CLEAR;
    a.storeOp = msaa ? VK_ATTACHMENT_STORE_OP_DONT_CARE : VK_ATTACHMENT_STORE_OP_STORE;
    a.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    a.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    a.initialLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    a.finalLayout = msaa ? VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL : VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
    attachments.push_back(a);
    a.format = depth_format;
    a.storeOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    a.finalLayout = VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL;
    attachments.push_back(a);
    if (msaa) {
      a.format = color;
      a.samples = VK_SAMPLE_COUNT_1_BIT;
      a.loadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
      a.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
      a.finalLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
      attachments.push_back(a);
    }
    VkAttachmentReference color_ref{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkAttachmentReference depth_ref{1, VK_IMAGE_LAYOUT_DEPTH_STENCIL_ATTACHMENT_OPTIMAL};
    VkAttachmentReference resolve_ref{2, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &color_ref;
    subpass.pDepthStencilAttachment = &depth_ref;
    subpass.pResolveAttachments = msaa ? &resolve_ref : nullptr;
    // In: the palette pass's writes before the vertex shaders; out: the attachment writes before the copy.
    VkSubpassDependency deps[2]{};
    deps[0].srcSubpass = VK_SUBPASS_EXTERNAL;
    deps[0].dstSubpass = 0;
    deps[0].srcStageMask = VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT | VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                           VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    deps[0].dstStageMask = VK_PIPELINE_STAGE_VERTEX_SHADER_BIT | VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT |
                           VK_PIPELINE_STAGE_EARLY_FRAGMENT_TESTS_BIT | VK_PIPELINE_STAGE_LATE_FRAGMENT_TESTS_BIT;
    deps[0].srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
    deps[0].dstAccessMask = VK_ACCESS_SHADER_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT | VK_ACCESS_COLOR_ATTACHMENT_READ_BIT |
                            VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_READ_BIT | VK_ACCESS_DEPTH_STENCIL_ATTACHMENT_WRITE_BIT;
    deps[1].srcSubpass = 0;
    deps[1].dstSubpass = VK_SUBPASS_EXTERNAL;
    deps[1].srcStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    deps[1].dstStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
    deps[1].srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    deps[1].dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
    auto rp = vk_struct<VkRenderPassCreateInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO);
    rp.attachmentCount = static_cast<std::uint32_t>(attachments.size());
    rp.pAttachments = attachments.data();
    rp.subpassCount = 1;
    rp.pSubpasses = &subpass;
    rp.dependencyCount = 2;
    rp.pDependencies = deps;
    VkRenderPass pass = VK_NULL_HANDLE;
    check(vkCreateRenderPass(device, &rp, nullptr, &pass), "vkCreateRenderPass");
    render_pass = RenderPassHandle(device, pass);
    std::vector<VkImageView> views;
    views.push_back(msaa ? color_msaa.view.get() : resolved.view.get());
    views.push_back(depth.view.get());
    if (msaa) views.push_back(resolved.view.get());
    auto fb = vk_struct<VkFramebufferCreateInfo>(VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO);
    fb.renderPass = pass;
    fb.attachmentCount = static_cast<std::uint32_t>(views.size());
    fb.pAttachments = views.data();
    fb.width = static_cast<std::uint32_t>(options.width);
    fb.height = static_cast<std::uint32_t>(options.height);
    fb.layers = 1;
    VkFramebuffer framebuffer_handle = VK_NULL_HANDLE;
    check(vkCreateFramebuffer(device, &fb, nullptr, &framebuffer_handle), "vkCreateFramebuffer");
    framebuffer = FramebufferHandle(device, framebuffer_handle);
    readback = buffer(static_cast<VkDeviceSize>(options.width) * options.height * 4, VK_BUFFER_USAGE_TRANSFER_DST_BIT);
  }

  void create_pipelines() {
    palette_layout = set_layout({{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr},
                                 {1, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr},
                                 {2, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_COMPUTE_BIT, nullptr}});
    draw_layout = set_layout({{0, VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 1, VK_SHADER_STAGE_VERTEX_BIT, nullptr},
                              {1, VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 1, VK_SHADER_STAGE_FRAGMENT_BIT, nullptr}});
    palette_pipeline_layout = pipeline_layout(palette_layout.get(), VK_SHADER_STAGE_COMPUTE_BIT, sizeof(PalettePush));
    const VkShaderStageFlags both = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT;
    mesh_pipeline_layout = pipeline_layout(draw_layout.get(), both, sizeof(MeshPush));
    stick_pipeline_layout = pipeline_layout(draw_layout.get(), both, sizeof(StickPush));
    grid_pipeline_layout = pipeline_layout(VK_NULL_HANDLE, VK_SHADER_STAGE_VERTEX_BIT, sizeof(glm::mat4));

    ShaderModuleHandle cs = shader_module(device, pose_palette_comp_spv);
    auto stage = vk_struct<VkPipelineShaderStageCreateInfo>(VK_STRUCTURE_TYPE_PIPELINE_SHADER_STAGE_CREATE_INFO);
    stage.stage = VK_SHADER_STAGE_COMPUTE_BIT;
    stage.module = cs.get();
    stage.pName = "main";
    auto ci = vk_struct<VkComputePipelineCreateInfo>(VK_STRUCTURE_TYPE_COMPUTE_PIPELINE_CREATE_INFO);
    ci.stage = stage;
    ci.layout = palette_pipeline_layout.get();
    VkPipeline compute = VK_NULL_HANDLE;
    check(vkCreateComputePipelines(device, context->pipeline_cache(), 1, &ci, nullptr, &compute), "vkCreateComputePipelines");
    palette_pipeline = PipelineHandle(device, compute);

    mesh_pipeline = graphics_pipeline({mesh_vert_spv, mesh_frag_spv, mesh_pipeline_layout.get(),
                                       {{0, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(MeshVertex, position)},
                                        {1, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(MeshVertex, normal)},
                                        {2, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(MeshVertex, uv)},
                                        {3, 0, VK_FORMAT_R32G32B32A32_UINT, offsetof(MeshVertex, joints)},
                                        {4, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(MeshVertex, weights)}},
                                       sizeof(MeshVertex), VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST, true, true});
    const std::vector<VkVertexInputAttributeDescription> stick_attributes = {
        {0, 0, VK_FORMAT_R32G32_UINT, offsetof(StickVertex, bone)}, {1, 0, VK_FORMAT_R32G32_SFLOAT, offsetof(StickVertex, corner)}};
    stick_pipeline = graphics_pipeline({stick_vert_spv, stick_frag_spv, stick_pipeline_layout.get(), stick_attributes,
                                        sizeof(StickVertex), VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST, true, true});
    stick_overlay_pipeline = graphics_pipeline({stick_vert_spv, stick_frag_spv, stick_pipeline_layout.get(), stick_attributes,
                                                sizeof(StickVertex), VK_PRIMITIVE_TOPOLOGY_TRIANGLE_LIST, false, false});
    grid_pipeline = graphics_pipeline({grid_vert_spv, flat_frag_spv, grid_pipeline_layout.get(),
                                       {{0, 0, VK_FORMAT_R32G32B32_SFLOAT, offsetof(GridVertex, position)},
                                        {1, 0, VK_FORMAT_R32G32B32A32_SFLOAT, offsetof(GridVertex, color)}},
                                       sizeof(GridVertex), VK_PRIMITIVE_TOPOLOGY_LINE_LIST, true, false});
  }

  void write_palette_set(CharacterData& c) const {
    VkDescriptorBufferInfo infos[3] = {{c.poses.buffer(), 0, VK_WHOLE_SIZE},
                                       {c.table.buffer(), 0, VK_WHOLE_SIZE},
                                       {c.palette.buffer(), 0, VK_WHOLE_SIZE}};
    VkWriteDescriptorSet writes[3];
    for (int i = 0; i < 3; ++i) {
      writes[i] = vk_struct<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
      writes[i].dstSet = c.palette_set;
      writes[i].dstBinding = static_cast<std::uint32_t>(i);
      writes[i].descriptorCount = 1;
      writes[i].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
      writes[i].pBufferInfo = &infos[i];
    }
    vkUpdateDescriptorSets(device, 3, writes, 0, nullptr);
  }

  void write_draw_set(VkDescriptorSet set, const CharacterData& c, VkImageView texture_view) const {
    VkDescriptorBufferInfo palette_info{c.palette.buffer(), 0, VK_WHOLE_SIZE};
    VkDescriptorImageInfo image_info{sampler.get(), texture_view, VK_IMAGE_LAYOUT_SHADER_READ_ONLY_OPTIMAL};
    VkWriteDescriptorSet writes[2];
    for (auto& w : writes) {
      w = vk_struct<VkWriteDescriptorSet>(VK_STRUCTURE_TYPE_WRITE_DESCRIPTOR_SET);
      w.dstSet = set;
      w.descriptorCount = 1;
    }
    writes[0].dstBinding = 0;
    writes[0].descriptorType = VK_DESCRIPTOR_TYPE_STORAGE_BUFFER;
    writes[0].pBufferInfo = &palette_info;
    writes[1].dstBinding = 1;
    writes[1].descriptorType = VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER;
    writes[1].pImageInfo = &image_info;
    vkUpdateDescriptorSets(device, 2, writes, 0, nullptr);
  }

  CharacterData& character(int index) {
    if (index < 0 || index >= static_cast<int>(characters.size()))
      throw Error("render: unknown character " + std::to_string(index), ErrorCode::kInvalidArgument);
    return *characters[index];
  }
};

Renderer::Renderer(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Renderer::Renderer(Renderer&&) noexcept = default;
Renderer& Renderer::operator=(Renderer&&) noexcept = default;
Renderer::~Renderer() {
  if (impl_ && impl_->device) vkDeviceWaitIdle(impl_->device);
}

int Renderer::width() const { return impl_->options.width; }
int Renderer::height() const { return impl_->options.height; }
int Renderer::samples() const { return static_cast<int>(impl_->samples); }

Result<Renderer> Renderer::create(gpu::Context& context, const RendererOptions& options) {
  try {
    if (options.format != VK_FORMAT_R8G8B8A8_SRGB && options.format != VK_FORMAT_B8G8R8A8_SRGB)
      return Error("render: the picture's format must be VK_FORMAT_R8G8B8A8_SRGB or VK_FORMAT_B8G8R8A8_SRGB", ErrorCode::kInvalidArgument);
    if (options.width <= 0 || options.height <= 0 || options.width > 8192 || options.height > 8192)
      return Error("render: image size " + std::to_string(options.width) + "x" + std::to_string(options.height) +
                       " out of range (1..8192)", ErrorCode::kInvalidArgument);
    {
      std::uint32_t n = 0;
      vkGetPhysicalDeviceQueueFamilyProperties(context.physical_device(), &n, nullptr);
      std::vector<VkQueueFamilyProperties> families(n);
      vkGetPhysicalDeviceQueueFamilyProperties(context.physical_device(), &n, families.data());
      if (context.queue_family() >= n || !(families[context.queue_family()].queueFlags & VK_QUEUE_GRAPHICS_BIT))
        return Error("render: the context's queue family has no graphics (create it with ContextOptions::graphics)",
                     ErrorCode::kUnsupported);
    }
    auto impl = std::make_unique<Impl>();
    Impl& r = *impl;
    r.context = &context;
    r.device = context.device();
    r.options = options;
    r.samples = pick_samples(context.properties().limits, options.samples);
    auto pool = vk_struct<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
    pool.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    pool.queueFamilyIndex = context.queue_family();
    VkCommandPool pool_handle = VK_NULL_HANDLE;
    check(vkCreateCommandPool(r.device, &pool, nullptr, &pool_handle), "vkCreateCommandPool");
    r.command_pool = CommandPoolHandle(r.device, pool_handle);
    auto fence = vk_struct<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
    VkFence fence_handle = VK_NULL_HANDLE;
    check(vkCreateFence(r.device, &fence, nullptr, &fence_handle), "vkCreateFence");
    r.fence = FenceHandle(r.device, fence_handle);
    r.create_targets();
    auto sampler = vk_struct<VkSamplerCreateInfo>(VK_STRUCTURE_TYPE_SAMPLER_CREATE_INFO);
    sampler.magFilter = VK_FILTER_LINEAR;
    sampler.minFilter = VK_FILTER_LINEAR;
    sampler.mipmapMode = VK_SAMPLER_MIPMAP_MODE_NEAREST;
    sampler.addressModeU = sampler.addressModeV = sampler.addressModeW = VK_SAMPLER_ADDRESS_MODE_REPEAT;
    sampler.maxLod = 0.0f;
    VkSampler sampler_handle = VK_NULL_HANDLE;
    check(vkCreateSampler(r.device, &sampler, nullptr, &sampler_handle), "vkCreateSampler");
    r.sampler = SamplerHandle(r.device, sampler_handle);
    const std::uint8_t white[4] = {255, 255, 255, 255};
    r.white = r.texture(white, 1, 1);
    r.create_pipelines();
    return Renderer(std::move(impl));
  } catch (const Error& e) {
    return e;
  }
}

Result<int> Renderer::add_character(const Skeleton& skeleton, const io::CharacterMeshes& meshes) {
  try {
    Impl& r = *impl_;
    const int n = skeleton.joint_count();
    if (n <= 0 || n > kMaxJoints)
      return Error("render: " + std::to_string(n) + " joints; the renderer draws 1 to " + std::to_string(kMaxJoints), ErrorCode::kLimit);
    auto c = std::make_unique<CharacterData>();
    c->joints = n;
    c->ancestor_world = skeleton.ancestor_world;
    c->table = r.buffer(static_cast<VkDeviceSize>(n) * RENDER_TABLE_BYTES_PER_JOINT, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    for (int j = 0; j < n; ++j) {
      auto* p = static_cast<std::uint8_t*>(c->table.data()) + static_cast<size_t>(j) * RENDER_TABLE_BYTES_PER_JOINT;
      std::memcpy(p, &skeleton.offset[j], 64);
      const glm::ivec4 parent(skeleton.parents[j], 0, 0, 0);
      std::memcpy(p + 64, &parent, 16);
    }
    c->table.flush(0, VK_WHOLE_SIZE);
    c->palette = r.buffer(static_cast<VkDeviceSize>(n) * kPaletteBytesPerJoint, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    c->pose_slots = 1;
    c->poses = r.buffer(static_cast<VkDeviceSize>(n) * kPoseBytesPerJoint, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    // Sticks: one quad per joint with a parent.
    std::vector<StickVertex> sticks;
    for (int j = 0; j < n; ++j) {
      if (skeleton.parents[j] < 0) continue;
      const glm::uvec2 bone(static_cast<unsigned>(skeleton.parents[j]), static_cast<unsigned>(j));
      for (const glm::vec2 corner : {glm::vec2(0, -1), glm::vec2(1, -1), glm::vec2(1, 1), glm::vec2(0, -1), glm::vec2(1, 1), glm::vec2(0, 1)})
        sticks.push_back({bone, corner});
    }
    c->stick_vertices = static_cast<std::uint32_t>(sticks.size());
    c->sticks = r.buffer(std::max<size_t>(1, sticks.size()) * sizeof(StickVertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    if (!sticks.empty()) std::memcpy(c->sticks.data(), sticks.data(), sticks.size() * sizeof(StickVertex));
    c->sticks.flush(0, VK_WHOLE_SIZE);

    // Textures, decoded once each.
    std::map<int, int> texture_of_image;
    for (const io::MeshPrimitive& p : meshes.primitives) {
      if (p.texture < 0 || texture_of_image.count(p.texture)) continue;
      const io::EncodedImage& encoded = meshes.images[p.texture];
      int w = 0, h = 0, channels = 0;
      unsigned char* pixels = stbi_load_from_memory(encoded.bytes.data(), static_cast<int>(encoded.bytes.size()), &w, &h, &channels, 4);
      if (!pixels) {
        texture_of_image[p.texture] = -1;
        continue;
      }
      try {
        c->textures.push_back(r.texture(pixels, w, h));
      } catch (...) {
        stbi_image_free(pixels);
        throw;
      }
      stbi_image_free(pixels);
      texture_of_image[p.texture] = static_cast<int>(c->textures.size()) - 1;
    }
    // Descriptor sets: the palette pass, the sticks, one per primitive.
    const std::uint32_t draw_sets = static_cast<std::uint32_t>(meshes.primitives.size()) + 1;
    VkDescriptorPoolSize sizes[2] = {{VK_DESCRIPTOR_TYPE_STORAGE_BUFFER, 3 + draw_sets},
                                     {VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, draw_sets}};
    auto pool = vk_struct<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    pool.maxSets = draw_sets + 1;
    pool.poolSizeCount = 2;
    pool.pPoolSizes = sizes;
    VkDescriptorPool pool_handle = VK_NULL_HANDLE;
    check(vkCreateDescriptorPool(r.device, &pool, nullptr, &pool_handle), "vkCreateDescriptorPool");
    c->pool = DescriptorPoolHandle(r.device, pool_handle);
    auto allocate = [&](VkDescriptorSetLayout layout) {
      auto info = vk_struct<VkDescriptorSetAllocateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_SET_ALLOCATE_INFO);
      info.descriptorPool = pool_handle;
      info.descriptorSetCount = 1;
      info.pSetLayouts = &layout;
      VkDescriptorSet set = VK_NULL_HANDLE;
      check(vkAllocateDescriptorSets(r.device, &info, &set), "vkAllocateDescriptorSets");
      return set;
    };
    c->palette_set = allocate(r.palette_layout.get());
    r.write_palette_set(*c);
    c->stick_set = allocate(r.draw_layout.get());
    r.write_draw_set(c->stick_set, *c, r.white.view.get());

    for (const io::MeshPrimitive& p : meshes.primitives) {
      Primitive prim;
      const size_t nv = p.positions.size();
      std::vector<MeshVertex> vertices(nv);
      for (size_t v = 0; v < nv; ++v) {
        vertices[v].position = p.positions[v];
        vertices[v].normal = v < p.normals.size() ? p.normals[v] : glm::vec3(0, 1, 0);
        vertices[v].uv = v < p.uvs.size() ? p.uvs[v] : glm::vec2(0.0f);
        vertices[v].joints = v < p.joints.size() ? glm::min(p.joints[v], glm::uvec4(static_cast<unsigned>(n - 1))) : glm::uvec4(0);
        vertices[v].weights = v < p.weights.size() ? p.weights[v] : glm::vec4(1, 0, 0, 0);
      }
      prim.vertices = r.buffer(nv * sizeof(MeshVertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
      std::memcpy(prim.vertices.data(), vertices.data(), nv * sizeof(MeshVertex));
      prim.vertices.flush(0, VK_WHOLE_SIZE);
      prim.indices = r.buffer(p.indices.size() * 4, VK_BUFFER_USAGE_INDEX_BUFFER_BIT);
      std::memcpy(prim.indices.data(), p.indices.data(), p.indices.size() * 4);
      prim.indices.flush(0, VK_WHOLE_SIZE);
      prim.index_count = static_cast<std::uint32_t>(p.indices.size());
      prim.base_color = p.base_color;
      const auto t = texture_of_image.find(p.texture);
      prim.texture = t == texture_of_image.end() ? -1 : t->second;
      prim.set = allocate(r.draw_layout.get());
      r.write_draw_set(prim.set, *c, prim.texture < 0 ? r.white.view.get() : c->textures[prim.texture].view.get());
      c->primitives.push_back(std::move(prim));
    }
    r.characters.push_back(std::move(c));
    return static_cast<int>(r.characters.size()) - 1;
  } catch (const Error& e) {
    return e;
  }
}

int Renderer::joint_count(int character) const { return impl_->character(character).joints; }

Status Renderer::reserve_poses(int character, int poses) {
  try {
    Impl& r = *impl_;
    CharacterData& c = r.character(character);
    if (poses <= 0) return Error("render: reserve_poses: " + std::to_string(poses) + " poses", ErrorCode::kInvalidArgument);
    if (poses == c.pose_slots) return ok_status();
    vkDeviceWaitIdle(r.device);  // the old buffer may be in a finished submission only, but be sure
    c.poses = r.buffer(static_cast<VkDeviceSize>(poses) * c.joints * kPoseBytesPerJoint, VK_BUFFER_USAGE_STORAGE_BUFFER_BIT);
    c.pose_slots = poses;
    r.write_palette_set(c);
    return ok_status();
  } catch (const Error& e) {
    return e;
  }
}

Status Renderer::upload_clip(int character, const DenseClip& clip) {
  try {
    Impl& r = *impl_;
    CharacterData& c = r.character(character);
    if (clip.joints != c.joints)
      return Error("render: upload_clip: the clip has " + std::to_string(clip.joints) + " joints, the character " + std::to_string(c.joints),
                   ErrorCode::kInvalidArgument);
    if (clip.frames > c.pose_slots) {
      Status s = reserve_poses(character, clip.frames);
      if (!s) return s;
    }
    const glm::mat4 rest_ancestor_inverse = glm::inverse(c.ancestor_world);
    auto* out = static_cast<float*>(c.poses.data());
    for (int f = 0; f < clip.frames; ++f) {
      std::span<const Transform> local = clip.frame(f);
      for (int j = 0; j < c.joints; ++j) {
        Transform t = local[j];
        if (j == 0 && static_cast<size_t>(f) < clip.ancestor_world.size() && clip.ancestor_world[f] != c.ancestor_world)
          t = Transform::from_matrix(rest_ancestor_inverse * clip.ancestor_world[f] * t.matrix());
        float* p = out + (static_cast<size_t>(f) * c.joints + j) * RENDER_POSE_VEC4S_PER_JOINT * 4;
        const float values[12] = {t.translation.x, t.translation.y, t.translation.z, 0.0f, t.rotation.x, t.rotation.y, t.rotation.z,
                                  t.rotation.w,    t.scale.x,       t.scale.y,       t.scale.z,       0.0f};
        std::memcpy(p, values, sizeof(values));
      }
    }
    c.poses.flush(0, VK_WHOLE_SIZE);
    return ok_status();
  } catch (const Error& e) {
    return e;
  }
}

gpu::HostOutput Renderer::pose_output(int character) const {
  const CharacterData& c = impl_->character(character);
  return {c.poses.buffer(), 0, c.poses.size()};
}

namespace {

// The scene's draws name known characters and pose slots, each character once.
Status check_scene(Renderer::Impl& r, const Scene& scene) {
  std::vector<char> drawn(r.characters.size(), 0);
  for (const CharacterDraw& d : scene.draws) {
    const CharacterData& c = r.character(d.character);
    if (d.pose < 0 || d.pose >= c.pose_slots)
      return Error("render: pose slot " + std::to_string(d.pose) + " of character " + std::to_string(d.character) +
                       " out of range (" + std::to_string(c.pose_slots) + " slots)",
                   ErrorCode::kInvalidArgument);
    if (drawn[d.character]++)
      return Error("render: character " + std::to_string(d.character) + " drawn twice in one scene",
                   ErrorCode::kInvalidArgument);
  }
  return ok_status();
}

// What render() draws, recorded into `cmd`: the grid's vertices written from the host, the palette
// pass, the render pass (the picture left in the resolved image, TRANSFER_SRC_OPTIMAL).
void record_scene(Renderer::Impl& r, const Scene& scene, VkCommandBuffer cmd) {
  const float w = static_cast<float>(r.options.width), h = static_cast<float>(r.options.height);
  const glm::mat4 view_proj = scene.camera.view_projection(w / h);

  // The grid: lines along two axes of the floor plane, fading out towards its edges.
  std::vector<GridVertex> grid;
  if (scene.grid_spacing > 0.0f && scene.grid_lines > 1) {
    const glm::vec3 up = glm::normalize(scene.grid_up);
    const glm::vec3 any = std::abs(up.x) < 0.9f ? glm::vec3(1, 0, 0) : glm::vec3(0, 0, 1);
    const glm::vec3 a = glm::normalize(glm::cross(up, any)), b = glm::cross(a, up);
    // Lines on multiples of the spacing (a grid that stays put while the character walks).
    const float ua = std::round(glm::dot(scene.grid_center, a) / scene.grid_spacing) * scene.grid_spacing;
    const float ub = std::round(glm::dot(scene.grid_center, b) / scene.grid_spacing) * scene.grid_spacing;
    const glm::vec3 center =
        scene.grid_center - a * (glm::dot(scene.grid_center, a) - ua) - b * (glm::dot(scene.grid_center, b) - ub);
    const int half = scene.grid_lines / 2;
    const float extent = static_cast<float>(half) * scene.grid_spacing;
    for (int i = -half; i <= half; ++i) {
      const float fade = 1.0f - 0.8f * static_cast<float>(std::abs(i)) / static_cast<float>(std::max(half, 1));
      const glm::vec4 color =
          i == 0 ? glm::vec4(0.35f, 0.37f, 0.42f, 1) : glm::vec4(glm::mix(glm::vec3(0.9f), glm::vec3(0.55f), fade), 1);
      const float o = static_cast<float>(i) * scene.grid_spacing;
      grid.push_back({center + a * o - b * extent, color});
      grid.push_back({center + a * o + b * extent, color});
      grid.push_back({center + b * o - a * extent, color});
      grid.push_back({center + b * o + a * extent, color});
    }
    if (!r.grid || r.grid.size() < grid.size() * sizeof(GridVertex))
      r.grid = r.buffer(grid.size() * sizeof(GridVertex), VK_BUFFER_USAGE_VERTEX_BUFFER_BIT);
    std::memcpy(r.grid.data(), grid.data(), grid.size() * sizeof(GridVertex));
    r.grid.flush(0, grid.size() * sizeof(GridVertex));
  }

  vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, r.palette_pipeline.get());
  for (const CharacterDraw& d : scene.draws) {
    const CharacterData& c = *r.characters[d.character];
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_COMPUTE, r.palette_pipeline_layout.get(), 0, 1, &c.palette_set,
                            0, nullptr);
    PalettePush push{c.ancestor_world, static_cast<std::uint32_t>(d.pose * c.joints),
                     static_cast<std::uint32_t>(c.joints)};
    vkCmdPushConstants(cmd, r.palette_pipeline_layout.get(), VK_SHADER_STAGE_COMPUTE_BIT, 0, sizeof(push), &push);
    vkCmdDispatch(cmd, 1, 1, 1);
  }
  // The palette writes before the vertex shaders: the render pass's external dependency.
  VkClearValue clears[3];
  const glm::vec3 bg = r.options.background;
  clears[0].color = {{bg.r, bg.g, bg.b, 1.0f}};
  clears[1].depthStencil = {1.0f, 0};
  clears[2].color = clears[0].color;
  auto begin = vk_struct<VkRenderPassBeginInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO);
  begin.renderPass = r.render_pass.get();
  begin.framebuffer = r.framebuffer.get();
  begin.renderArea = {{0, 0},
                      {static_cast<std::uint32_t>(r.options.width), static_cast<std::uint32_t>(r.options.height)}};
  begin.clearValueCount = r.samples != VK_SAMPLE_COUNT_1_BIT ? 3 : 2;
  begin.pClearValues = clears;
  vkCmdBeginRenderPass(cmd, &begin, VK_SUBPASS_CONTENTS_INLINE);
  const VkDeviceSize zero = 0;
  if (!grid.empty()) {
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, r.grid_pipeline.get());
    vkCmdPushConstants(cmd, r.grid_pipeline_layout.get(), VK_SHADER_STAGE_VERTEX_BIT, 0, sizeof(glm::mat4), &view_proj);
    VkBuffer gb = r.grid.buffer();
    vkCmdBindVertexBuffers(cmd, 0, 1, &gb, &zero);
    vkCmdDraw(cmd, static_cast<std::uint32_t>(grid.size()), 1, 0, 0);
  }
  const VkShaderStageFlags both = VK_SHADER_STAGE_VERTEX_BIT | VK_SHADER_STAGE_FRAGMENT_BIT;
  const glm::vec3 light = glm::normalize(scene.light_direction);
  for (const CharacterDraw& d : scene.draws) {
    const CharacterData& c = *r.characters[d.character];
    if (!d.mesh || c.primitives.empty()) continue;
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, r.mesh_pipeline.get());
    for (const Primitive& p : c.primitives) {
      MeshPush push{view_proj, p.base_color, glm::vec4(light, 0.0f)};
      vkCmdPushConstants(cmd, r.mesh_pipeline_layout.get(), both, 0, sizeof(push), &push);
      vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, r.mesh_pipeline_layout.get(), 0, 1, &p.set, 0,
                              nullptr);
      VkBuffer vb = p.vertices.buffer();
      vkCmdBindVertexBuffers(cmd, 0, 1, &vb, &zero);
      vkCmdBindIndexBuffer(cmd, p.indices.buffer(), 0, VK_INDEX_TYPE_UINT32);
      vkCmdDrawIndexed(cmd, p.index_count, 1, 0, 0, 0);
    }
  }
  for (const CharacterDraw& d : scene.draws) {
    const CharacterData& c = *r.characters[d.character];
    const bool has_mesh = d.mesh && !c.primitives.empty();
    if ((!d.sticks && has_mesh) || c.stick_vertices == 0) continue;
    // Over a mesh the sticks ignore depth (they would hide inside it); alone they are depth-tested.
    vkCmdBindPipeline(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS,
                      has_mesh ? r.stick_overlay_pipeline.get() : r.stick_pipeline.get());
    const float width_px = d.stick_width_px > 0 ? d.stick_width_px : std::max(3.0f, h / 100.0f);
    StickPush push{view_proj, glm::vec4(d.stick_color, 1.0f), glm::vec4(w, h, width_px, 0.0f)};
    vkCmdPushConstants(cmd, r.stick_pipeline_layout.get(), both, 0, sizeof(push), &push);
    vkCmdBindDescriptorSets(cmd, VK_PIPELINE_BIND_POINT_GRAPHICS, r.stick_pipeline_layout.get(), 0, 1, &c.stick_set, 0,
                            nullptr);
    VkBuffer sb = c.sticks.buffer();
    vkCmdBindVertexBuffers(cmd, 0, 1, &sb, &zero);
    vkCmdDraw(cmd, c.stick_vertices, 1, 0, 0);
  }
  vkCmdEndRenderPass(cmd);
}

}  // namespace

Result<Image> Renderer::render(const Scene& scene, const std::function<Status(VkCommandBuffer)>& record_before) {
  try {
    Impl& r = *impl_;
    if (Status s = check_scene(r, scene); !s) return s.error();
    Status recorded = ok_status();
    r.submit_now([&](VkCommandBuffer cmd) {
      if (record_before) {
        recorded = record_before(cmd);
        if (!recorded) return;
        // The retargeter's writes (and any host writes) before the palette pass reads the poses.
        auto barrier = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
        barrier.srcAccessMask = VK_ACCESS_SHADER_WRITE_BIT;
        barrier.dstAccessMask = VK_ACCESS_SHADER_READ_BIT;
        vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, VK_PIPELINE_STAGE_COMPUTE_SHADER_BIT, 0, 1,
                             &barrier, 0, nullptr, 0, nullptr);
      }
      record_scene(r, scene, cmd);
      VkBufferImageCopy region{};
      region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
      region.imageExtent = {static_cast<std::uint32_t>(r.options.width), static_cast<std::uint32_t>(r.options.height),
                            1};
      vkCmdCopyImageToBuffer(cmd, r.resolved.image.get(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, r.readback.buffer(), 1,
                             &region);
      auto to_host = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
      to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
      vkCmdPipelineBarrier(cmd, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr,
                           0, nullptr);
    });
    if (!recorded) return recorded.error();
    r.readback.invalidate(0, VK_WHOLE_SIZE);
    Image image;
    image.width = r.options.width;
    image.height = r.options.height;
    const auto* bytes = static_cast<const std::uint8_t*>(r.readback.data());
    image.pixels.assign(bytes, bytes + static_cast<size_t>(r.options.width) * r.options.height * 4);
    if (r.options.format == VK_FORMAT_B8G8R8A8_SRGB)  // the Image is RGBA
      for (size_t i = 0; i < image.pixels.size(); i += 4) std::swap(image.pixels[i], image.pixels[i + 2]);
    return image;
  } catch (const Error& e) {
    return e;
  }
}

Status Renderer::record(const Scene& scene, VkCommandBuffer cmd) {
  try {
    Impl& r = *impl_;
    if (Status s = check_scene(r, scene); !s) return s;
    record_scene(r, scene, cmd);
    return ok_status();
  } catch (const Error& e) {
    return e;
  }
}

VkImage Renderer::picture() const { return impl_->resolved.image.get(); }

}  // namespace chainshift::render
