// chainshift view's window: see window.h.
#define GLFW_INCLUDE_NONE
#define GLFW_INCLUDE_VULKAN
#include "window.h"

#include <GLFW/glfw3.h>
#include <imgui.h>
#include <imgui_impl_glfw.h>
#include <imgui_impl_vulkan.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <optional>
#include <thread>
#include <vector>

#include "chainshift/device.h"
#include "chainshift/gpu.h"
#include "chainshift/io.h"
#include "chainshift/render.h"
#include "panel.h"
#include "script.h"
#include "vk_handles.h"

namespace chainshift::view {

namespace {

using gpu::check;
using gpu::vk_struct;
using Clock = std::chrono::steady_clock;

using ImageViewHandle = gpu::DeviceObject<VkImageView, vkDestroyImageView>;
using RenderPassHandle = gpu::DeviceObject<VkRenderPass, vkDestroyRenderPass>;
using FramebufferHandle = gpu::DeviceObject<VkFramebuffer, vkDestroyFramebuffer>;
using SemaphoreHandle = gpu::DeviceObject<VkSemaphore, vkDestroySemaphore>;
using SwapchainHandle = gpu::DeviceObject<VkSwapchainKHR, vkDestroySwapchainKHR>;

std::atomic<int> g_validation_messages{0};
std::string g_glfw_error;
std::atomic<bool> g_resized{false};  // GLFW's framebuffer-size callback: the swapchain no longer fits

void imgui_check(VkResult r) {
  if (r < 0) {
    std::fprintf(stderr, "chainshift view: ImGui's Vulkan backend: %s\n", gpu::result_name(r));
    std::abort();
  }
}

// GLFW and its window: terminated last, after the surface made on it.
struct GlfwWindow {
  GLFWwindow* window = nullptr;
  GlfwWindow(int width, int height, const std::string& title) {
    glfwSetErrorCallback([](int, const char* message) { g_glfw_error = message ? message : ""; });
    if (!glfwInit())
      throw Error("chainshift view needs a display (GLFW: " + (g_glfw_error.empty() ? std::string("init failed") : g_glfw_error) +
                  "); without one, run it under xvfb-run");
    if (!glfwVulkanSupported()) {
      glfwTerminate();
      throw Error("chainshift view: GLFW finds no Vulkan loader that presents to this display");
    }
    glfwWindowHint(GLFW_CLIENT_API, GLFW_NO_API);
    glfwWindowHint(GLFW_RESIZABLE, GLFW_TRUE);
    window = glfwCreateWindow(width, height, title.c_str(), nullptr, nullptr);
    if (window) glfwSetFramebufferSizeCallback(window, [](GLFWwindow*, int, int) { g_resized = true; });
    if (!window) {
      glfwTerminate();
      throw Error("chainshift view: cannot open a " + std::to_string(width) + "x" + std::to_string(height) + " window (GLFW: " +
                  g_glfw_error + ")");
    }
  }
  ~GlfwWindow() {
    glfwDestroyWindow(window);
    glfwTerminate();
  }
  GlfwWindow(const GlfwWindow&) = delete;
  GlfwWindow& operator=(const GlfwWindow&) = delete;
};

// The window's surface, made on the context's instance while gpu::Context::create runs
// (ContextOptions::on_instance); destroyed before the context and its instance.
struct Surface {
  VkInstance instance = VK_NULL_HANDLE;
  VkSurfaceKHR surface = VK_NULL_HANDLE;
  Surface() = default;
  Surface(const Surface&) = delete;
  Surface& operator=(const Surface&) = delete;
  ~Surface() {
    if (surface) vkDestroySurfaceKHR(instance, surface, nullptr);
  }
};

// Whether a queue family of `device` presents to `surface`.
bool presents(VkPhysicalDevice device, std::uint32_t family, VkSurfaceKHR surface) {
  VkBool32 ok = VK_FALSE;
  return vkGetPhysicalDeviceSurfaceSupportKHR(device, family, surface, &ok) == VK_SUCCESS && ok;
}

// Orbit camera around a character: `center` on its floor, angles and zoom of the controls.
render::Camera orbit_camera(const CanonicalFrame& frame, const glm::vec3& floor, float extent, float aspect, const ViewControls& c) {
  render::Camera camera;
  const glm::vec3 center = floor + frame.up * (0.5f * extent);
  const float yaw = glm::radians(c.yaw), pitch = glm::radians(c.pitch);
  float distance = 0.5f * extent * 1.3f / std::tan(0.5f * camera.fov_y);
  distance *= std::max(1.0f, 0.75f / aspect) * c.zoom;
  const glm::vec3 around = std::cos(yaw) * frame.forward + std::sin(yaw) * frame.left;
  camera.eye = center + distance * (std::cos(pitch) * around + std::sin(pitch) * frame.up);
  camera.target = center;
  camera.up = frame.up;
  camera.near_plane = 0.01f * distance;
  camera.far_plane = 10.0f * distance + 10.0f * extent;
  return camera;
}

class Window {
 public:
  Window(Session& session, const WindowOptions& options)
      : session_(session),
        options_(options),
        glfw_(options.width, options.height, "chainshift view: " + session.files().source + " -> " + session.files().target) {
    // The library's context, on an instance with the window system's surface extensions and a device
    // whose queue draws, computes and presents to the window; the renderer draws on it.
    gpu::ContextOptions co;
    co.graphics = true;
    co.validation = options.validation;
    co.on_validation_message = [](const std::string&) { ++g_validation_messages; };
    co.pipeline_cache_path = default_pipeline_cache_path();
    co.application_name = "chainshift view";
    if (const char* name = std::getenv("CHAINSHIFT_GPU_DEVICE")) co.device_name_contains = name;
    std::uint32_t count = 0;
    const char** required = glfwGetRequiredInstanceExtensions(&count);
    if (!required) throw Error("chainshift view: GLFW gives no Vulkan surface extensions for this display");
    co.instance_extensions.assign(required, required + count);
    co.device_extensions = {VK_KHR_SWAPCHAIN_EXTENSION_NAME};
    co.on_instance = [this](VkInstance instance) {
      surface_.instance = instance;
      check(glfwCreateWindowSurface(instance, glfw_.window, nullptr, &surface_.surface), "glfwCreateWindowSurface");
    };
    co.accept_queue_family = [this](VkPhysicalDevice d, std::uint32_t f) { return presents(d, f, surface_.surface); };
    Result<gpu::Context> context = gpu::Context::create(co);
    if (!context) {
      surface_.surface = VK_NULL_HANDLE;  // its instance is gone with the failed context
      throw Error("chainshift view: no Vulkan device draws and presents to this window: " + std::string(context.error().what()));
    }
    context_.emplace(std::move(context).take());
    device_ = context_->device();
    create_swapchain();
    create_frame_objects();
    create_swapchain_objects();
    source_meshes_ = io::read_meshes(session.source()).take();
    target_meshes_ = io::read_meshes(session.target()).take();
    create_renderer();
    source_extent_ = std::max(session.source_rig().frame.height, render::mesh_extent(source_meshes_, session.source_rig().frame));
    target_extent_ = std::max(session.target_rig().frame.height, render::mesh_extent(target_meshes_, session.target_rig().frame));
    init_imgui();
  }

  ~Window() {
    if (device_) vkDeviceWaitIdle(device_);
    if (imgui_) {
      ImGui_ImplVulkan_Shutdown();
      ImGui_ImplGlfw_Shutdown();
      ImGui::DestroyContext();
    }
    source_renderer_.reset();
    target_renderer_.reset();
  }
  Window(const Window&) = delete;
  Window& operator=(const Window&) = delete;

  void run(std::vector<ScriptAction> script) {
    if (!options_.script.empty()) {
      script_ = std::move(script);
      controls_.playing = false;
    }
    refresh();
    while (!quit_ && !glfwWindowShouldClose(glfw_.window)) {
      glfwPollEvents();
      if (!options_.script.empty()) run_script();
      if (quit_) break;
      frame();
    }
    if (!options_.script.empty() && next_action_ < script_.size())
      throw Error(options_.script + ": the window closed before the script ended");
  }

  // The window's size: the swapchain, the layout and the renderer made again for it. A minimised
  // window (a 0x0 framebuffer) waits here until it is shown again (or closed).
  void recreate_swapchain() {
    g_resized = false;
    int w = 0, h = 0;
    glfwGetFramebufferSize(glfw_.window, &w, &h);
    while ((w == 0 || h == 0) && !glfwWindowShouldClose(glfw_.window)) {
      glfwWaitEvents();
      glfwGetFramebufferSize(glfw_.window, &w, &h);
    }
    if (w == 0 || h == 0) return;
    check(vkDeviceWaitIdle(device_), "vkDeviceWaitIdle");
    const int old_view_width = view_width_;
    const std::uint32_t old_height = extent_.height;
    framebuffers_.clear();
    views_.clear();
    rendered_.clear();
    create_swapchain();
    create_swapchain_objects();
    if (view_width_ != old_view_width || extent_.height != old_height) create_renderer();
    swapchain_stale_ = false;
  }

 private:
  // ---- Setup ----

  void create_swapchain() {
    VkSurfaceCapabilitiesKHR caps;
    check(vkGetPhysicalDeviceSurfaceCapabilitiesKHR(context_->physical_device(), surface_.surface, &caps), "vkGetPhysicalDeviceSurfaceCapabilitiesKHR");
    std::uint32_t n = 0;
    vkGetPhysicalDeviceSurfaceFormatsKHR(context_->physical_device(), surface_.surface, &n, nullptr);
    std::vector<VkSurfaceFormatKHR> formats(n);
    vkGetPhysicalDeviceSurfaceFormatsKHR(context_->physical_device(), surface_.surface, &n, formats.data());
    // UNORM: the renderer's pixels are already sRGB-encoded, and ImGui's colours are too.
    bool found = false;
    for (VkFormat wanted : {VK_FORMAT_B8G8R8A8_UNORM, VK_FORMAT_R8G8B8A8_UNORM})
      for (const VkSurfaceFormatKHR& f : formats)
        if (!found && f.format == wanted) format_ = f, found = true;
    if (!found) throw Error("chainshift view: the window offers no 8-bit UNORM RGBA or BGRA surface format");
    bgra_ = format_.format == VK_FORMAT_B8G8R8A8_UNORM;
    n = 0;
    vkGetPhysicalDeviceSurfacePresentModesKHR(context_->physical_device(), surface_.surface, &n, nullptr);
    std::vector<VkPresentModeKHR> modes(n);
    vkGetPhysicalDeviceSurfacePresentModesKHR(context_->physical_device(), surface_.surface, &n, modes.data());
    VkPresentModeKHR mode = VK_PRESENT_MODE_FIFO_KHR;
    const bool vsync = options_.vsync && options_.script.empty();
    if (!vsync)
      for (VkPresentModeKHR wanted : {VK_PRESENT_MODE_IMMEDIATE_KHR, VK_PRESENT_MODE_MAILBOX_KHR})
        if (mode == VK_PRESENT_MODE_FIFO_KHR && std::find(modes.begin(), modes.end(), wanted) != modes.end()) mode = wanted;
    extent_ = caps.currentExtent;
    if (extent_.width == 0xFFFFFFFFu) {
      int w = 0, h = 0;
      glfwGetFramebufferSize(glfw_.window, &w, &h);
      extent_ = {std::clamp(static_cast<std::uint32_t>(w), caps.minImageExtent.width, caps.maxImageExtent.width),
                 std::clamp(static_cast<std::uint32_t>(h), caps.minImageExtent.height, caps.maxImageExtent.height)};
    }
    const VkImageUsageFlags need = VK_IMAGE_USAGE_COLOR_ATTACHMENT_BIT | VK_IMAGE_USAGE_TRANSFER_DST_BIT;
    if ((caps.supportedUsageFlags & need) != need) throw Error("chainshift view: the window's images cannot be copied to");
    can_screenshot_ = (caps.supportedUsageFlags & VK_IMAGE_USAGE_TRANSFER_SRC_BIT) != 0;
    std::uint32_t images = std::max(caps.minImageCount + 1, 2u);
    if (caps.maxImageCount > 0) images = std::min(images, caps.maxImageCount);
    auto sci = vk_struct<VkSwapchainCreateInfoKHR>(VK_STRUCTURE_TYPE_SWAPCHAIN_CREATE_INFO_KHR);
    sci.surface = surface_.surface;
    sci.minImageCount = images;
    sci.imageFormat = format_.format;
    sci.imageColorSpace = format_.colorSpace;
    sci.imageExtent = extent_;
    sci.imageArrayLayers = 1;
    sci.imageUsage = need | (can_screenshot_ ? VK_IMAGE_USAGE_TRANSFER_SRC_BIT : 0);
    sci.imageSharingMode = VK_SHARING_MODE_EXCLUSIVE;
    sci.preTransform = caps.currentTransform;
    sci.compositeAlpha = VK_COMPOSITE_ALPHA_OPAQUE_BIT_KHR;
    sci.presentMode = mode;
    sci.clipped = VK_TRUE;
    sci.oldSwapchain = swapchain_.get();  // replaced (and then destroyed) on a resize
    VkSwapchainKHR swapchain = VK_NULL_HANDLE;
    check(vkCreateSwapchainKHR(device_, &sci, nullptr, &swapchain), "vkCreateSwapchainKHR");
    swapchain_ = SwapchainHandle(device_, swapchain);
    n = 0;
    vkGetSwapchainImagesKHR(device_, swapchain, &n, nullptr);
    images_.resize(n);
    vkGetSwapchainImagesKHR(device_, swapchain, &n, images_.data());

    // The layout: the panel on the right, the two views side by side on the rest.
    panel_width_ = std::clamp(static_cast<int>(extent_.width * 0.3f), 260, 420);
    view_width_ = std::max(32, (static_cast<int>(extent_.width) - panel_width_) / 2);
    panel_width_ = static_cast<int>(extent_.width) - 2 * view_width_;
  }

  void create_frame_objects() {
    VkDevice device = device_;
    auto attachment = VkAttachmentDescription{};
    attachment.format = format_.format;
    attachment.samples = VK_SAMPLE_COUNT_1_BIT;
    attachment.loadOp = VK_ATTACHMENT_LOAD_OP_LOAD;  // the views are copied in first
    attachment.storeOp = VK_ATTACHMENT_STORE_OP_STORE;
    attachment.stencilLoadOp = VK_ATTACHMENT_LOAD_OP_DONT_CARE;
    attachment.stencilStoreOp = VK_ATTACHMENT_STORE_OP_DONT_CARE;
    attachment.initialLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    attachment.finalLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
    VkAttachmentReference color{0, VK_IMAGE_LAYOUT_COLOR_ATTACHMENT_OPTIMAL};
    VkSubpassDescription subpass{};
    subpass.pipelineBindPoint = VK_PIPELINE_BIND_POINT_GRAPHICS;
    subpass.colorAttachmentCount = 1;
    subpass.pColorAttachments = &color;
    VkSubpassDependency dependency{};
    dependency.srcSubpass = VK_SUBPASS_EXTERNAL;
    dependency.dstSubpass = 0;
    dependency.srcStageMask = VK_PIPELINE_STAGE_TRANSFER_BIT;
    dependency.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    dependency.dstStageMask = VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT;
    dependency.dstAccessMask = VK_ACCESS_COLOR_ATTACHMENT_READ_BIT | VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
    auto rpi = vk_struct<VkRenderPassCreateInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_CREATE_INFO);
    rpi.attachmentCount = 1;
    rpi.pAttachments = &attachment;
    rpi.subpassCount = 1;
    rpi.pSubpasses = &subpass;
    rpi.dependencyCount = 1;
    rpi.pDependencies = &dependency;
    VkRenderPass pass = VK_NULL_HANDLE;
    check(vkCreateRenderPass(device, &rpi, nullptr, &pass), "vkCreateRenderPass");
    render_pass_ = RenderPassHandle(device, pass);

    acquired_ = make_semaphore();

    auto cpi = vk_struct<VkCommandPoolCreateInfo>(VK_STRUCTURE_TYPE_COMMAND_POOL_CREATE_INFO);
    cpi.flags = VK_COMMAND_POOL_CREATE_RESET_COMMAND_BUFFER_BIT;
    cpi.queueFamilyIndex = context_->queue_family();
    VkCommandPool pool = VK_NULL_HANDLE;
    check(vkCreateCommandPool(device, &cpi, nullptr, &pool), "vkCreateCommandPool");
    command_pool_ = gpu::CommandPoolHandle(device, pool);
    auto cbi = vk_struct<VkCommandBufferAllocateInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_ALLOCATE_INFO);
    cbi.commandPool = pool;
    cbi.level = VK_COMMAND_BUFFER_LEVEL_PRIMARY;
    cbi.commandBufferCount = 1;
    check(vkAllocateCommandBuffers(device, &cbi, &cmd_), "vkAllocateCommandBuffers");
    auto fci = vk_struct<VkFenceCreateInfo>(VK_STRUCTURE_TYPE_FENCE_CREATE_INFO);
    fci.flags = VK_FENCE_CREATE_SIGNALED_BIT;
    VkFence fence = VK_NULL_HANDLE;
    check(vkCreateFence(device, &fci, nullptr, &fence), "vkCreateFence");
    fence_ = gpu::FenceHandle(device, fence);

    const VkDescriptorPoolSize sizes[] = {{VK_DESCRIPTOR_TYPE_COMBINED_IMAGE_SAMPLER, 16}};
    auto dpi = vk_struct<VkDescriptorPoolCreateInfo>(VK_STRUCTURE_TYPE_DESCRIPTOR_POOL_CREATE_INFO);
    dpi.flags = VK_DESCRIPTOR_POOL_CREATE_FREE_DESCRIPTOR_SET_BIT;
    dpi.maxSets = 16;
    dpi.poolSizeCount = 1;
    dpi.pPoolSizes = sizes;
    VkDescriptorPool dp = VK_NULL_HANDLE;
    check(vkCreateDescriptorPool(device, &dpi, nullptr, &dp), "vkCreateDescriptorPool");
    descriptor_pool_ = gpu::DescriptorPoolHandle(device, dp);
  }

  // What depends on the swapchain's images and size: views, framebuffers, semaphores, the
  // screenshot's read-back buffer.
  void create_swapchain_objects() {
    VkDevice device = device_;
    VkRenderPass pass = render_pass_.get();
    for (VkImage image : images_) {
      auto ivi = vk_struct<VkImageViewCreateInfo>(VK_STRUCTURE_TYPE_IMAGE_VIEW_CREATE_INFO);
      ivi.image = image;
      ivi.viewType = VK_IMAGE_VIEW_TYPE_2D;
      ivi.format = format_.format;
      ivi.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
      VkImageView view = VK_NULL_HANDLE;
      check(vkCreateImageView(device, &ivi, nullptr, &view), "vkCreateImageView");
      views_.emplace_back(device, view);
      auto fbi = vk_struct<VkFramebufferCreateInfo>(VK_STRUCTURE_TYPE_FRAMEBUFFER_CREATE_INFO);
      fbi.renderPass = pass;
      fbi.attachmentCount = 1;
      fbi.pAttachments = &view;
      fbi.width = extent_.width;
      fbi.height = extent_.height;
      fbi.layers = 1;
      VkFramebuffer fb = VK_NULL_HANDLE;
      check(vkCreateFramebuffer(device, &fbi, nullptr, &fb), "vkCreateFramebuffer");
      framebuffers_.emplace_back(device, fb);
      rendered_.push_back(make_semaphore());
    }

    const VkDeviceSize bytes = static_cast<VkDeviceSize>(extent_.width) * extent_.height * 4;
    readback_ = gpu::MappedBuffer(device, context_->memory_properties(), context_->properties().limits, bytes, VK_BUFFER_USAGE_TRANSFER_DST_BIT, false);
  }

  // The renderers for the current view size, one a view (each picture is copied into the frame
  // after both are drawn, in one submission), in the swapchain's byte order so that the copy is a
  // plain one, with both characters and their current clips.
  void create_renderer() {
    source_renderer_.reset();
    target_renderer_.reset();
    render::RendererOptions ro;
    ro.width = view_width_;
    ro.height = static_cast<int>(extent_.height);
    ro.samples = options_.samples > 0 ? options_.samples : context_->is_cpu_device() ? 1 : 4;
    ro.format = bgra_ ? VK_FORMAT_B8G8R8A8_SRGB : VK_FORMAT_R8G8B8A8_SRGB;
    source_renderer_.emplace(render::Renderer::create(*context_, ro).take());
    target_renderer_.emplace(render::Renderer::create(*context_, ro).take());
    source_index_ = source_renderer_->add_character(session_.source().skeleton, source_meshes_).take();
    target_index_ = target_renderer_->add_character(session_.target().skeleton, target_meshes_).take();
    drawn_views_.reset();
    if (session_.revision() > 0) upload_poses();
  }

  SemaphoreHandle make_semaphore() {
    auto si = vk_struct<VkSemaphoreCreateInfo>(VK_STRUCTURE_TYPE_SEMAPHORE_CREATE_INFO);
    VkSemaphore s = VK_NULL_HANDLE;
    check(vkCreateSemaphore(device_, &si, nullptr, &s), "vkCreateSemaphore");
    return SemaphoreHandle(device_, s);
  }

  void init_imgui() {
    IMGUI_CHECKVERSION();
    ImGui::CreateContext();
    imgui_ = true;
    ImGui::GetIO().IniFilename = nullptr;  // no imgui.ini beside the user's files
    ImGui::StyleColorsDark();
    ImGui_ImplGlfw_InitForVulkan(glfw_.window, true);
    ImGui_ImplVulkan_InitInfo info{};
    info.Instance = context_->instance();
    info.PhysicalDevice = context_->physical_device();
    info.Device = device_;
    info.QueueFamily = context_->queue_family();
    info.Queue = context_->queue();
    info.DescriptorPool = descriptor_pool_.get();
    info.MinImageCount = 2;
    info.ImageCount = std::max<std::uint32_t>(2, static_cast<std::uint32_t>(images_.size()));
    info.MSAASamples = VK_SAMPLE_COUNT_1_BIT;
    info.CheckVkResultFn = &imgui_check;
    ImGui_ImplVulkan_Init(&info, render_pass_.get());
    // The font texture, uploaded once.
    wait_fence();
    reset_fence();
    begin_commands();
    ImGui_ImplVulkan_CreateFontsTexture(cmd_);
    check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
    auto submit = vk_struct<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd_;
    check(vkQueueSubmit(context_->queue(), 1, &submit, fence_.get()), "vkQueueSubmit (fonts)");
    wait_fence();
    ImGui_ImplVulkan_DestroyFontUploadObjects();
  }

  void wait_fence() {
    VkFence f = fence_.get();
    check(vkWaitForFences(device_, 1, &f, VK_TRUE, UINT64_MAX), "vkWaitForFences");
  }
  void reset_fence() {
    VkFence f = fence_.get();
    check(vkResetFences(device_, 1, &f), "vkResetFences");
  }

  void begin_commands() {
    check(vkResetCommandBuffer(cmd_, 0), "vkResetCommandBuffer");
    auto begin = vk_struct<VkCommandBufferBeginInfo>(VK_STRUCTURE_TYPE_COMMAND_BUFFER_BEGIN_INFO);
    begin.flags = VK_COMMAND_BUFFER_USAGE_ONE_TIME_SUBMIT_BIT;
    check(vkBeginCommandBuffer(cmd_, &begin), "vkBeginCommandBuffer");
  }

  // ---- State ----

  // Re-runs the retarget when the session changed, and uploads both characters' frames.
  void refresh() {
    const auto start = Clock::now();
    Status s = session_.update();
    if (!s) {
      if (!options_.script.empty()) throw s.error();
      controls_.status = std::string("retarget failed: ") + s.error().what();
      if (session_.revision() == 0) throw s.error();
      return;
    }
    controls_.retarget_ms = std::chrono::duration<double, std::milli>(Clock::now() - start).count();
    upload_poses();
    const ClipWork& work = session_.work();
    const DenseClip& result = session_.result();
    source_world_ = world_transforms(session_.source().skeleton, work.frames);
    target_world_ = world_transforms(session_.target().skeleton, result);
    planted_.clear();
    if (plants(work.plan, work.contacts)) planted_ = plant_targets(work.plan, work.frames, work.contacts);
    controls_.frame = std::clamp(controls_.frame, 0, std::max(0, result.frames - 1));
  }

  // Both characters' frames of the session's retarget into the renderer's pose slots.
  void upload_poses() {
    wait_fence();  // the frame in flight reads the pose buffers
    const ClipWork& work = session_.work();
    const DenseClip& result = session_.result();
    source_renderer_->reserve_poses(source_index_, work.frames.frames).take();
    source_renderer_->upload_clip(source_index_, work.frames).take();
    target_renderer_->reserve_poses(target_index_, result.frames).take();
    target_renderer_->upload_clip(target_index_, result).take();
  }

  int frames() const { return session_.result().frames; }

  void advance_playback() {
    const int n = frames();
    if (!controls_.playing || n <= 1) return;
    if (!options_.script.empty()) {  // a script: one clip frame per drawn frame
      controls_.frame = (controls_.frame + 1) % n;
      return;
    }
    const std::vector<float>& times = session_.work().frames.times;
    const double duration = times.back() - times.front();
    controls_.time += ImGui::GetIO().DeltaTime * controls_.speed;
    if (duration > 0.0) controls_.time = std::fmod(controls_.time, duration);
    const float t = static_cast<float>(controls_.time) + times.front();
    controls_.frame = static_cast<int>(std::upper_bound(times.begin(), times.end(), t) - times.begin()) - 1;
    controls_.frame = std::clamp(controls_.frame, 0, n - 1);
  }

  void camera_input() {
    const ImGuiIO& io = ImGui::GetIO();
    if (io.WantCaptureMouse || io.MousePos.x >= 2.0f * view_width_) return;
    if (ImGui::IsMouseDragging(ImGuiMouseButton_Left)) {
      controls_.yaw -= io.MouseDelta.x * 0.4f;
      controls_.pitch = std::clamp(controls_.pitch + io.MouseDelta.y * 0.4f, -85.0f, 85.0f);
    }
    if (io.MouseWheel != 0.0f) controls_.zoom = std::clamp(controls_.zoom * std::pow(0.9f, io.MouseWheel), 0.1f, 10.0f);
    if (!io.WantCaptureKeyboard && ImGui::IsKeyPressed(ImGui::GetKeyIndex(ImGuiKey_Space))) controls_.playing = !controls_.playing;
  }

  // ---- One frame ----

  struct ViewScene {
    render::Scene scene;
    glm::mat4 view_projection{1.0f};
  };

  ViewScene scene_for(bool is_target) {
    const Rig& rig = is_target ? session_.target_rig() : session_.source_rig();
    const Skeleton& skeleton = is_target ? session_.target().skeleton : session_.source().skeleton;
    const std::vector<glm::mat4>& world = is_target ? target_world_ : source_world_;
    const size_t joints = static_cast<size_t>(skeleton.joint_count());
    const std::span<const glm::mat4> pose(world.data() + static_cast<size_t>(controls_.frame) * joints, joints);
    const glm::vec3 floor = render::ground_below(pose, rig.armature.pelvis, rig.frame.up);
    const float aspect = static_cast<float>(view_width_) / static_cast<float>(extent_.height);
    ViewScene v;
    v.scene.camera = orbit_camera(rig.frame, floor, is_target ? target_extent_ : source_extent_, aspect, controls_);
    v.scene.grid_center = floor;
    v.scene.grid_up = rig.frame.up;
    v.scene.grid_spacing = 0.25f * rig.frame.height;
    render::CharacterDraw draw;
    draw.character = is_target ? target_index_ : source_index_;
    draw.pose = controls_.frame;
    draw.mesh = controls_.meshes;
    draw.sticks = controls_.sticks;
    draw.stick_color = is_target ? glm::vec3(0.1f, 0.35f, 0.8f) : glm::vec3(0.85f, 0.25f, 0.1f);
    v.scene.draws.push_back(draw);
    v.view_projection = v.scene.camera.view_projection(aspect);
    return v;
  }

  // Window pixel of a world point in the view at x0, or nothing behind the camera.
  std::optional<ImVec2> project(const glm::mat4& view_projection, const glm::vec3& p, float x0) const {
    const glm::vec4 c = view_projection * glm::vec4(p, 1.0f);
    if (c.w <= 1e-6f) return std::nullopt;
    return ImVec2(x0 + (c.x / c.w * 0.5f + 0.5f) * view_width_, (c.y / c.w * 0.5f + 0.5f) * extent_.height);
  }

  // The IK chains' ends (rings: the chains that solve) and planted goals (dots), over the target.
  void draw_markers(const glm::mat4& view_projection) {
    ImDrawList* list = ImGui::GetBackgroundDrawList();
    const RetargetPlan& plan = session_.work().plan;
    const size_t joints = static_cast<size_t>(session_.target().skeleton.joint_count());
    const float x0 = static_cast<float>(view_width_);
    const size_t chains = plan.ik_chains.size();
    for (size_t c = 0; c < chains; ++c) {
      const RetargetPlan::IkChain& chain = plan.ik_chains[c];
      if (!chain.solve || chain.count <= 0) continue;
      const int end = plan.ik_joints[static_cast<size_t>(chain.first + chain.count - 1)];
      const glm::vec3 at(target_world_[static_cast<size_t>(controls_.frame) * joints + static_cast<size_t>(end)][3]);
      if (auto px = project(view_projection, at, x0)) list->AddCircle(*px, 7.0f, IM_COL32(255, 210, 40, 255), 16, 2.0f);
      if (planted_.empty()) continue;
      const glm::vec4 goal = planted_[static_cast<size_t>(controls_.frame) * chains + c];
      if (goal.w <= 0.0f) continue;
      if (auto px = project(view_projection, glm::vec3(goal), x0))
        list->AddCircleFilled(*px, 5.0f, IM_COL32(40, 220, 90, static_cast<int>(80 + 175 * goal.w)), 12);
    }
  }

  void frame() {
    // A new size comes as GLFW's framebuffer-size event (asking the size each frame would be a
    // round trip to the display server, which waits for the frames it has not shown yet).
    if (swapchain_stale_ || g_resized.exchange(false)) {
      recreate_swapchain();
      if (swapchain_stale_) return;  // closed while minimised
    }
    const auto frame_start = Clock::now();
    ImGui_ImplVulkan_NewFrame();
    // GLFW's queries of the window and the pointer for ImGui: round trips to the display server,
    // which answers once it has taken the frames sent before.
    ImGui_ImplGlfw_NewFrame();
    const auto input_done = Clock::now();
    timing_.input += std::chrono::duration<double, std::milli>(input_done - frame_start).count();
    ImGui::NewFrame();
    const PanelResult ui = draw_panel(session_, controls_, static_cast<float>(2 * view_width_), static_cast<float>(panel_width_),
                                      static_cast<float>(extent_.height));
    camera_input();
    if (ui.rematch) session_.rematch();
    if (ui.rematch || ui.retarget) refresh();
    if (ui.save_mapping) report(session_.save_mapping(controls_.mapping_path), "mapping saved to " + controls_.mapping_path);
    if (ui.save_settings) report(session_.save_settings(controls_.settings_path), "settings saved to " + controls_.settings_path);
    if (ui.bake || ui.bake_all) report(session_.bake(controls_.bake_path, ui.bake_all), "baked to " + controls_.bake_path);
    advance_playback();

    ViewScene source = scene_for(false), target = scene_for(true);
    if (controls_.markers) draw_markers(target.view_projection);
    // Labels, each clipped to its view.
    ImDrawList* bg = ImGui::GetBackgroundDrawList();
    const std::string& clip_name = session_.source().clips[static_cast<size_t>(session_.clip)].name;
    auto label = [&](float x, const std::string& text) {
      const ImVec4 clip(x, 0.0f, x + static_cast<float>(view_width_) - 4.0f, static_cast<float>(extent_.height));
      bg->AddText(nullptr, 0.0f, ImVec2(x + 8.0f, 6.0f), IM_COL32(20, 20, 20, 255), text.c_str(), nullptr, 0.0f, &clip);
    };
    label(0.0f, "source: " + std::filesystem::path(session_.files().source).filename().string() + "\nclip: " + clip_name);
    label(static_cast<float>(view_width_), "target: " + std::filesystem::path(session_.files().target).filename().string() + "\nframe " +
                                               std::to_string(controls_.frame + 1) + " of " + std::to_string(frames()));
    bg->AddLine(ImVec2(static_cast<float>(view_width_), 0.0f), ImVec2(static_cast<float>(view_width_), static_cast<float>(extent_.height)),
                IM_COL32(150, 150, 150, 255));
    ImGui::Render();

    timing_.panel += std::chrono::duration<double, std::milli>(Clock::now() - input_done).count();
    if (!present(ImGui::GetDrawData(), source.scene, target.scene)) return;  // out of date: made again next frame
    controls_.frame_ms = std::chrono::duration<double, std::milli>(Clock::now() - frame_start).count();
    ++drawn_;
    if (frames_left_ > 0) --frames_left_;
  }

  void report(const Status& s, const std::string& done) {
    if (s) {
      controls_.status = done;
      std::printf("view: %s\n", done.c_str());
      return;
    }
    controls_.status = s.error().what();
    if (!options_.script.empty()) throw s.error();
  }

  // What the views show; a paused, unchanged frame is not drawn again (its pictures stay in the
  // renderers' images and are copied into the frame as they are).
  struct ViewsKey {
    int frame = -1;
    float yaw = 0, pitch = 0, zoom = 0;
    bool sticks = false, meshes = false;
    std::uint64_t revision = 0;
    bool operator==(const ViewsKey&) const = default;
  };

  // Draws the frame: the two views rendered and copied into the swapchain image, the panel over
  // them, one submission, one frame in flight (its fence waited for before the next one is
  // recorded). False when the swapchain no longer fits the window (nothing drawn; it is made again).
  bool present(ImDrawData* draw_data, const render::Scene& source, const render::Scene& target) {
    auto start = Clock::now();
    auto lap = [&](double& into) {
      const auto now = Clock::now();
      into += std::chrono::duration<double, std::milli>(now - start).count();
      start = now;
    };
    VkDevice device = device_;
    wait_fence();  // the previous frame's commands, and the renderers' host-written buffers, are free
    lap(timing_.wait);
    std::uint32_t index = 0;
    const VkResult acquired = vkAcquireNextImageKHR(device, swapchain_.get(), UINT64_MAX, acquired_.get(), VK_NULL_HANDLE, &index);
    if (acquired == VK_ERROR_OUT_OF_DATE_KHR) {
      swapchain_stale_ = true;
      return false;
    }
    if (acquired == VK_SUBOPTIMAL_KHR) swapchain_stale_ = true;  // this frame still presents
    else check(acquired, "vkAcquireNextImageKHR");
    const bool screenshot = !screenshot_path_.empty();
    begin_commands();
    const ViewsKey key{controls_.frame, controls_.yaw, controls_.pitch, controls_.zoom, controls_.sticks, controls_.meshes, session_.revision()};
    if (!drawn_views_ || !(*drawn_views_ == key)) {
      source_renderer_->record(source, cmd_).take();
      target_renderer_->record(target, cmd_).take();
      drawn_views_ = key;
      ++timing_.views_drawn;
    }
    VkImageMemoryBarrier to_copy = vk_struct<VkImageMemoryBarrier>(VK_STRUCTURE_TYPE_IMAGE_MEMORY_BARRIER);
    to_copy.srcAccessMask = 0;
    to_copy.dstAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
    to_copy.oldLayout = VK_IMAGE_LAYOUT_UNDEFINED;
    to_copy.newLayout = VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL;
    to_copy.srcQueueFamilyIndex = to_copy.dstQueueFamilyIndex = VK_QUEUE_FAMILY_IGNORED;
    to_copy.image = images_[index];
    to_copy.subresourceRange = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 1, 0, 1};
    vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0, nullptr, 1, &to_copy);
    // The pictures are in the swapchain's byte order (sRGB-encoded, as the UNORM image takes them):
    // plain copies, no conversion.
    VkImageCopy view{};
    view.srcSubresource = view.dstSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    view.extent = {static_cast<std::uint32_t>(view_width_), extent_.height, 1};
    vkCmdCopyImage(cmd_, source_renderer_->picture(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, images_[index], VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                   1, &view);
    view.dstOffset = {view_width_, 0, 0};
    vkCmdCopyImage(cmd_, target_renderer_->picture(), VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, images_[index], VK_IMAGE_LAYOUT_TRANSFER_DST_OPTIMAL,
                   1, &view);
    auto begin = vk_struct<VkRenderPassBeginInfo>(VK_STRUCTURE_TYPE_RENDER_PASS_BEGIN_INFO);
    begin.renderPass = render_pass_.get();
    begin.framebuffer = framebuffers_[index].get();
    begin.renderArea = {{0, 0}, extent_};
    vkCmdBeginRenderPass(cmd_, &begin, VK_SUBPASS_CONTENTS_INLINE);
    // Under the panel: a flat grey.
    VkClearAttachment panel{};
    panel.aspectMask = VK_IMAGE_ASPECT_COLOR_BIT;
    panel.clearValue.color = {{40.0f / 255.0f, 40.0f / 255.0f, 40.0f / 255.0f, 1.0f}};
    const VkClearRect panel_rect{{{2 * view_width_, 0}, {static_cast<std::uint32_t>(panel_width_), extent_.height}}, 0, 1};
    vkCmdClearAttachments(cmd_, 1, &panel, 1, &panel_rect);
    ImGui_ImplVulkan_RenderDrawData(draw_data, cmd_);
    vkCmdEndRenderPass(cmd_);
    VkBufferImageCopy region{};
    region.imageSubresource = {VK_IMAGE_ASPECT_COLOR_BIT, 0, 0, 1};
    region.imageExtent = {extent_.width, extent_.height, 1};
    if (screenshot) {
      VkImageMemoryBarrier to_read = to_copy;
      to_read.srcAccessMask = VK_ACCESS_COLOR_ATTACHMENT_WRITE_BIT;
      to_read.dstAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
      to_read.oldLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
      to_read.newLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
      vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_COLOR_ATTACHMENT_OUTPUT_BIT, VK_PIPELINE_STAGE_TRANSFER_BIT, 0, 0, nullptr, 0, nullptr, 1,
                           &to_read);
      vkCmdCopyImageToBuffer(cmd_, images_[index], VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, readback_.buffer(), 1, &region);
      VkImageMemoryBarrier to_present = to_copy;
      to_present.srcAccessMask = VK_ACCESS_TRANSFER_READ_BIT;
      to_present.dstAccessMask = 0;
      to_present.oldLayout = VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL;
      to_present.newLayout = VK_IMAGE_LAYOUT_PRESENT_SRC_KHR;
      vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_BOTTOM_OF_PIPE_BIT, 0, 0, nullptr, 0, nullptr, 1,
                           &to_present);
      auto to_host = vk_struct<VkMemoryBarrier>(VK_STRUCTURE_TYPE_MEMORY_BARRIER);
      to_host.srcAccessMask = VK_ACCESS_TRANSFER_WRITE_BIT;
      to_host.dstAccessMask = VK_ACCESS_HOST_READ_BIT;
      vkCmdPipelineBarrier(cmd_, VK_PIPELINE_STAGE_TRANSFER_BIT, VK_PIPELINE_STAGE_HOST_BIT, 0, 1, &to_host, 0, nullptr, 0, nullptr);
    }
    check(vkEndCommandBuffer(cmd_), "vkEndCommandBuffer");
    reset_fence();
    const VkPipelineStageFlags wait_stage = VK_PIPELINE_STAGE_TRANSFER_BIT;
    VkSemaphore acquired_semaphore = acquired_.get(), rendered = rendered_[index].get();
    auto submit = vk_struct<VkSubmitInfo>(VK_STRUCTURE_TYPE_SUBMIT_INFO);
    submit.waitSemaphoreCount = 1;
    submit.pWaitSemaphores = &acquired_semaphore;
    submit.pWaitDstStageMask = &wait_stage;
    submit.commandBufferCount = 1;
    submit.pCommandBuffers = &cmd_;
    submit.signalSemaphoreCount = 1;
    submit.pSignalSemaphores = &rendered;
    check(vkQueueSubmit(context_->queue(), 1, &submit, fence_.get()), "vkQueueSubmit (frame)");
    lap(timing_.record);
    // A CPU device's presentation waits for the frame's commands before it sends the image to the
    // display; waiting here first costs nothing and times the two apart.
    if (context_->is_cpu_device()) wait_fence();
    lap(timing_.device);
    auto pi = vk_struct<VkPresentInfoKHR>(VK_STRUCTURE_TYPE_PRESENT_INFO_KHR);
    pi.waitSemaphoreCount = 1;
    pi.pWaitSemaphores = &rendered;
    VkSwapchainKHR swapchain = swapchain_.get();
    pi.swapchainCount = 1;
    pi.pSwapchains = &swapchain;
    pi.pImageIndices = &index;
    const VkResult presented = vkQueuePresentKHR(context_->queue(), &pi);
    if (presented == VK_ERROR_OUT_OF_DATE_KHR || presented == VK_SUBOPTIMAL_KHR) swapchain_stale_ = true;
    else check(presented, "vkQueuePresentKHR");
    lap(timing_.present);
    if (screenshot) {
      wait_fence();
      write_screenshot();
    }
    return true;
  }

  void write_screenshot() {
    readback_.invalidate(0, VK_WHOLE_SIZE);
    const int width = screenshot_viewport_ ? 2 * view_width_ : static_cast<int>(extent_.width);
    render::Image image(width, static_cast<int>(extent_.height));
    const auto* src = static_cast<const std::uint8_t*>(readback_.data());
    for (int y = 0; y < image.height; ++y)
      for (int x = 0; x < width; ++x) {
        const std::uint8_t* p = src + (static_cast<size_t>(y) * extent_.width + static_cast<size_t>(x)) * 4;
        image.set(x, y, bgra_ ? glm::u8vec4(p[2], p[1], p[0], 255) : glm::u8vec4(p[0], p[1], p[2], 255));
      }
    const std::string path = screenshot_path_;
    screenshot_path_.clear();
    report(render::write_png(path, image), "screenshot " + std::to_string(image.width) + "x" + std::to_string(image.height) + " written to " + path);
  }

  // ---- Script ----

  int find_chain(const Rig& rig, const std::string& name, const ScriptAction& a) const {
    if (name == "-") return -1;
    const int c = rig.armature.find_chain(name);
    if (c < 0) throw Error(options_.script + ":" + std::to_string(a.line) + ": no chain '" + name + "'");
    return c;
  }

  // Runs actions until one needs frames drawn (advance, screenshot, bench) or the script ends.
  void run_script() {
    if (frames_left_ > 0) return;
    if (bench_frames_ > 0) {
      const double ms = std::chrono::duration<double, std::milli>(Clock::now() - bench_start_).count();
      const FrameTiming t = timing_.since(bench_timing_);
      const double n = bench_frames_;
      std::printf("view: %d frames at %ux%u (views %dx%u, %s and %s, %d MSAA samples) in %.1f ms: %.1f frames per second; a frame: "
                  "input (display server round trips) %.2f ms, panel and scenes %.2f ms, wait for the previous frame %.2f ms, record and submit %.2f ms, the device's work %.2f ms "
                  "(both views rendered in %lld of the %d frames), present %.2f ms; on %s\n",
                  bench_frames_, extent_.width, extent_.height, view_width_, extent_.height,
                  source_meshes_.primitives.empty() ? "source sticks" : "source skinned",
                  target_meshes_.primitives.empty() ? "target sticks" : "target skinned", source_renderer_->samples(), ms, 1000.0 * n / ms,
                  t.input / n, t.panel / n, t.wait / n, t.record / n, t.device / n, t.views_drawn, bench_frames_, t.present / n,
                  context_->device_name().c_str());
      std::fflush(stdout);
      bench_frames_ = 0;
    }
    bool changed = false;
    while (next_action_ < script_.size() && frames_left_ == 0 && screenshot_path_.empty()) {
      const ScriptAction& a = script_[next_action_++];
      const std::string& v = a.verb;
      auto fail = [&](const Error& e) { throw Error(options_.script + ":" + std::to_string(a.line) + ": " + v + ": " + e.what()); };
      if (v == "set") {
        if (Status s = session_.set_setting(a.args[0], a.args[1]); !s) fail(s.error());
        changed = true;
      } else if (v == "weights") {
        Result<MatchWeights> w = parse_weights(a.args[0], session_.weights);
        if (!w) fail(w.error());
        session_.weights = w.value();
        session_.rematch();
        changed = true;
      } else if (v == "rematch") {
        session_.rematch();
        changed = true;
      } else if (v == "pair") {
        session_.set_pair(find_chain(session_.target_rig(), a.args[0], a), find_chain(session_.source_rig(), a.args[1], a));
        changed = true;
      } else if (v == "drop") {  // a source chain's chip (- the "unpaired" chip) onto a row
        changed |= session_.drop_pair({find_chain(session_.source_rig(), a.args[0], a), -1}, find_chain(session_.target_rig(), a.args[1], a));
      } else if (v == "drop-row") {  // a row (its source chain) onto another row, or onto "unpaired"
        const int from = find_chain(session_.target_rig(), a.args[0], a);
        if (from < 0) fail(Error("takes the target chain whose row is dragged"));
        const int source = session_.mapping.pairs.at(static_cast<size_t>(from)).source_chain;
        changed |= session_.drop_pair({source, from}, a.args[1] == "unpaired" ? -1 : find_chain(session_.target_rig(), a.args[1], a));
      } else if (v == "clip") {
        int found = -1;
        for (size_t c = 0; c < session_.source().clips.size(); ++c)
          if (session_.source().clips[c].name == a.args[0]) found = static_cast<int>(c);
        if (found < 0) fail(Error("the source has no clip '" + a.args[0] + "'"));
        session_.clip = found;
        changed = true;
      } else if (v == "play" || v == "pause") {
        controls_.playing = v == "play";
      } else if (v == "frame") {
        if (changed) refresh(), changed = false;
        controls_.frame = std::clamp(std::stoi(a.args[0]), 0, std::max(0, frames() - 1));
      } else if (v == "advance") {
        frames_left_ = std::stoi(a.args[0]);
      } else if (v == "sticks") {
        controls_.sticks = a.args[0] == "on";
      } else if (v == "orbit") {
        controls_.yaw = std::stof(a.args[0]);
        controls_.pitch = std::stof(a.args[1]);
      } else if (v == "zoom") {
        controls_.zoom = std::stof(a.args[0]);
      } else if (v == "resize") {
        resize_to(std::stoi(a.args[0]), std::stoi(a.args[1]), a);
      } else if (v == "screenshot") {
        if (!can_screenshot_) fail(Error("this window's images cannot be read back"));
        screenshot_path_ = a.args[0];
        screenshot_viewport_ = a.args.size() == 2;
      } else if (v == "save-mapping" || v == "save-settings" || v == "bake" || v == "bake-all") {
        if (changed) refresh(), changed = false;
        const Status s = v == "save-mapping"    ? session_.save_mapping(a.args[0])
                         : v == "save-settings" ? session_.save_settings(a.args[0])
                                                : session_.bake(a.args[0], v == "bake-all");
        if (!s) fail(s.error());
        std::printf("view: %s %s\n", v == "save-mapping" ? "mapping saved to" : v == "save-settings" ? "settings saved to" : "baked to",
                    a.args[0].c_str());
      } else if (v == "bench") {
        if (changed) refresh(), changed = false;
        bench_frames_ = frames_left_ = std::stoi(a.args[0]);
        bench_start_ = Clock::now();
        bench_timing_ = timing_;
      } else if (v == "quit") {
        quit_ = true;
        break;
      }
    }
    if (changed) refresh();
    if (next_action_ >= script_.size() && frames_left_ == 0 && screenshot_path_.empty() && bench_frames_ == 0) quit_ = true;
  }

  // `resize W H`: the window asked for that size; the swapchain is made again once the window has it.
  void resize_to(int width, int height, const ScriptAction& a) {
    glfwSetWindowSize(glfw_.window, width, height);
    const auto asked = Clock::now();
    int w = 0, h = 0;
    for (;;) {
      glfwPollEvents();
      glfwGetFramebufferSize(glfw_.window, &w, &h);
      if (w == width && h == height) break;
      if (Clock::now() - asked > std::chrono::seconds(5))
        throw Error(options_.script + ":" + std::to_string(a.line) + ": resize: asked for " + std::to_string(width) + "x" +
                    std::to_string(height) + ", the window stays " + std::to_string(w) + "x" + std::to_string(h));
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    recreate_swapchain();
  }

  Session& session_;
  WindowOptions options_;
  GlfwWindow glfw_;
  std::optional<gpu::Context> context_;  // destroyed after every Vulkan object below
  Surface surface_;
  VkDevice device_ = VK_NULL_HANDLE;
  VkSurfaceFormatKHR format_{};
  bool bgra_ = false, can_screenshot_ = false;
  bool swapchain_stale_ = false;  // out of date or suboptimal: made again before the next frame
  VkExtent2D extent_{};
  int panel_width_ = 0, view_width_ = 0;
  SwapchainHandle swapchain_;
  std::vector<VkImage> images_;
  RenderPassHandle render_pass_;
  std::vector<ImageViewHandle> views_;
  std::vector<FramebufferHandle> framebuffers_;
  std::vector<SemaphoreHandle> rendered_;
  SemaphoreHandle acquired_;
  gpu::CommandPoolHandle command_pool_;
  VkCommandBuffer cmd_ = VK_NULL_HANDLE;
  gpu::FenceHandle fence_;
  gpu::MappedBuffer readback_;
  gpu::DescriptorPoolHandle descriptor_pool_;
  bool imgui_ = false;
  std::optional<render::Renderer> source_renderer_, target_renderer_;
  std::optional<ViewsKey> drawn_views_;  // what the renderers' pictures show
  io::CharacterMeshes source_meshes_, target_meshes_;
  int source_index_ = 0, target_index_ = 0;
  float source_extent_ = 1.0f, target_extent_ = 1.0f;
  std::vector<glm::mat4> source_world_, target_world_;
  std::vector<glm::vec4> planted_;
  ViewControls controls_;

  std::vector<ScriptAction> script_;
  size_t next_action_ = 0;
  int frames_left_ = 0, bench_frames_ = 0;
  Clock::time_point bench_start_{};
  // Where a frame's time goes (ms, summed over the frames drawn), for the bench action.
  struct FrameTiming {
    double input = 0, panel = 0, wait = 0, record = 0, device = 0, present = 0;
    long long views_drawn = 0;
    FrameTiming since(const FrameTiming& o) const {
      return {input - o.input, panel - o.panel, wait - o.wait, record - o.record, device - o.device, present - o.present, views_drawn - o.views_drawn};
    }
  };
  FrameTiming timing_, bench_timing_;
  long long drawn_ = 0;
  std::string screenshot_path_;
  bool screenshot_viewport_ = false;
  bool quit_ = false;
};

}  // namespace

void run_window(Session& session, const WindowOptions& options) {
  g_validation_messages = 0;
  // The script is read before the window opens: a bad one fails without a display.
  std::vector<ScriptAction> script;
  if (!options.script.empty()) script = read_script(options.script).take();
  {
    Window window(session, options);
    window.run(std::move(script));
  }
  if (options.validation && g_validation_messages.load() > 0)
    throw Error("chainshift view: " + std::to_string(g_validation_messages.load()) + " Vulkan validation message(s) (printed above)");
}

}  // namespace chainshift::view
