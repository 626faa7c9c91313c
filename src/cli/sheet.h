// A retarget drawn by the preview renderer (chainshift_render): the source and the target side by
// side at picked frames of one clip, one cell per character, view and frame, and the contact sheet
// made of them. Shared by `chainshift preview` (its sheet and its animation frames) and
// `chainshift bake --report` (a small sheet per job). Built with the renderer only.
#pragma once
#ifdef CHAINSHIFT_WITH_RENDER

#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "chainshift/character.h"
#include "chainshift/device.h"
#include "chainshift/gpu.h"
#include "chainshift/matching.h"
#include "chainshift/render.h"

namespace chainshift::cli {

// What to draw. Every pointer must stay valid while the PairRenderer lives.
struct PairScene {
  const Character* source = nullptr;
  const Character* target = nullptr;
  const Rig* source_rig = nullptr;
  const Rig* target_rig = nullptr;
  const ClipWork* work = nullptr;  // the clip's plan, dense source frames and contacts
  // The retargeted clip, every frame of work->frames (a host result, as bake writes it); null: the
  // clip is retargeted here by the Vulkan backend on the renderer's device, straight into the
  // renderer's pose buffer (a plan the kernel does not cover: on the CPU, uploaded).
  const DenseClip* target_frames = nullptr;
  std::vector<int> frames;  // frames of work->frames to show, in order
  int cell_width = 256, cell_height = 256;
  std::function<void(const std::string&)> log;  // the retargeter's notes (may be empty)
};

// `n` frames evenly over `total`, first and last included (n clamped to [1, total]).
std::vector<int> spread_frames(int total, int n);

class PairRenderer {
 public:
  // Uploads both characters and the poses; throws Error (a Vulkan failure, a context without
  // graphics).
  PairRenderer(gpu::Context& context, const PairScene& scene);
  ~PairRenderer();
  PairRenderer(const PairRenderer&) = delete;
  PairRenderer& operator=(const PairRenderer&) = delete;

  int frames() const;             // scene.frames.size()
  float time(int k) const;        // the source time of picked frame k (seconds)
  // One view of one character at picked frame k (cell_width x cell_height).
  render::Image cell(int k, render::ViewAngle view, bool is_target);
  // "source  t=0.50s" (or target) at (x, y) + 4 px.
  void label(render::Image& image, int x, int y, int k, bool is_target) const;
  // Every picked frame as source | target across, one row per view, separators between frames, the
  // view named in the first cell of its row; a 22-pixel title above (none when `title` is empty).
  render::Image contact_sheet(std::span<const render::ViewAngle> views, const std::string& title);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace chainshift::cli

#endif  // CHAINSHIFT_WITH_RENDER
