// chainshift view's window: GLFW, a Vulkan swapchain on the device the preview renderer draws on
// (the window's own instance and device, lent to the renderer through gpu::Context::borrow), the
// two characters drawn by render::Renderer each frame (source left, target right) and copied into
// the swapchain image, the ImGui panel drawn over it.
#pragma once

#include <string>

#include "session.h"

namespace chainshift::view {

struct WindowOptions {
  int width = 1280, height = 720;
  int samples = 0;            // the renderer's MSAA samples; 0: 4, or 1 on a CPU device (lavapipe)
  bool validation = false;    // VK_LAYER_KHRONOS_validation; any message fails the run at exit
  std::string script;         // --script FILE (empty: interactive)
  bool vsync = true;          // FIFO presentation; off in a script (immediate, else mailbox, when offered)
};

// Runs until the window closes or the script quits. Throws Error (no display, no Vulkan device that
// presents, a failed script action, validation messages).
void run_window(Session& session, const WindowOptions& options);

}  // namespace chainshift::view
