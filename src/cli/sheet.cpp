// The source and the target of a retarget drawn side by side (sheet.h).
#ifdef CHAINSHIFT_WITH_RENDER

#include "sheet.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <optional>

#include "chainshift/io.h"

namespace chainshift::cli {

namespace {

// Frames of `dense` at the given indices.
DenseClip pick_frames(const DenseClip& dense, const std::vector<int>& frames) {
  DenseClip out;
  out.frames = static_cast<int>(frames.size());
  out.joints = dense.joints;
  for (int f : frames) {
    out.times.push_back(dense.times[f]);
    const auto local = dense.frame(f);
    out.local.insert(out.local.end(), local.begin(), local.end());
    out.ancestor_world.push_back(dense.ancestor_world[f]);
  }
  return out;
}

}  // namespace

std::vector<int> spread_frames(int total, int n) {
  n = std::max(1, std::min(n, total));
  std::vector<int> frames;
  for (int k = 0; k < n; ++k)
    frames.push_back(n == 1 ? 0 : static_cast<int>(std::lround(static_cast<double>(k) * (total - 1) / (n - 1))));
  return frames;
}

struct PairRenderer::Impl {
  PairScene scene;
  std::optional<gpu::VulkanRetargeter> retargeter;
  std::optional<render::Renderer> renderer;
  io::CharacterMeshes source_meshes, target_meshes;
  int source_index = 0, target_index = 0;
  DenseClip source_frames;  // the picked frames
  std::vector<glm::mat4> source_world;
  float source_extent = 0.0f, target_extent = 0.0f;
  render::Footprint source_footprint, target_footprint;
  // Per picked frame: the pelvis's horizontal shift toward planted feet (plant_targets' row end;
  // zero without planting), which the camera follows too.
  std::vector<glm::vec3> target_shift;
  bool staged = false;  // a retarget staged into the pose buffer, run with the first render
  // Pose slot of picked frame k on the target: the clip's frame (the whole clip is retargeted or
  // uploaded, as retarget does: planting needs every frame of a contact).
  int target_slot(int k) const { return scene.frames[static_cast<size_t>(k)]; }
};

PairRenderer::PairRenderer(gpu::Context& context, const PairScene& scene) : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.scene = scene;
  const ClipWork& work = *scene.work;
  const int total = work.frames.frames;
  if (total <= 0) throw Error("clip '" + work.name + "' has no frames");
  for (int f : scene.frames)
    if (f < 0 || f >= total) throw Error("clip '" + work.name + "': frame " + std::to_string(f) + " is outside the clip");
  m.source_frames = pick_frames(work.frames, scene.frames);

  render::RendererOptions render_options;
  render_options.width = scene.cell_width;
  render_options.height = scene.cell_height;
  m.renderer.emplace(render::Renderer::create(context, render_options).take());
  render::Renderer& renderer = *m.renderer;
  m.source_meshes = io::read_meshes(*scene.source).take();
  m.target_meshes = io::read_meshes(*scene.target).take();
  m.source_index = renderer.add_character(scene.source->skeleton, m.source_meshes).take();
  m.target_index = renderer.add_character(scene.target->skeleton, m.target_meshes).take();
  renderer.upload_clip(m.source_index, m.source_frames).take();

  if (scene.target_frames) {
    renderer.upload_clip(m.target_index, *scene.target_frames).take();
  } else {
    gpu::RetargeterOptions retargeter_options;
    retargeter_options.log = scene.log;
    m.retargeter.emplace(gpu::VulkanRetargeter::create(context, retargeter_options).take());
    const int plan = m.retargeter->add_plan(work.plan).take();
    const std::vector<gpu::Job> jobs = {{plan, &work.frames, 0, total, &work.contacts}};
    if (m.retargeter->on_gpu(plan)) {
      renderer.reserve_poses(m.target_index, total).take();
      m.retargeter->stage(jobs, renderer.pose_output(m.target_index)).take();
      m.staged = true;
    } else {
      std::vector<DenseClip> out = m.retargeter->run(jobs).take();
      renderer.upload_clip(m.target_index, out[0]).take();
    }
  }

  m.source_world = world_transforms(scene.source->skeleton, m.source_frames);
  m.target_shift.assign(scene.frames.size(), glm::vec3(0.0f));
  if (plants(work.plan, work.contacts)) {
    const std::vector<glm::vec4> table = plant_targets(work.plan, work.frames, work.contacts);
    const size_t row = plant_row(work.plan), nc = work.plan.ik_chains.size();
    for (size_t k = 0; k < scene.frames.size(); ++k) m.target_shift[k] = glm::vec3(table[static_cast<size_t>(scene.frames[k]) * row + nc]);
  }
  m.source_extent = std::max(scene.source_rig->frame.height, render::mesh_extent(m.source_meshes, scene.source_rig->frame));
  m.target_extent = std::max(scene.target_rig->frame.height, render::mesh_extent(m.target_meshes, scene.target_rig->frame));
  m.source_footprint = render::footprint(scene.source->skeleton, m.source_meshes, scene.source_rig->frame, scene.source_rig->armature.pelvis);
  m.target_footprint = render::footprint(scene.target->skeleton, m.target_meshes, scene.target_rig->frame, scene.target_rig->armature.pelvis);
}

PairRenderer::~PairRenderer() = default;

int PairRenderer::frames() const { return impl_->source_frames.frames; }

float PairRenderer::time(int k) const { return impl_->source_frames.times[static_cast<size_t>(k)]; }

render::Image PairRenderer::cell(int k, render::ViewAngle view, bool is_target) {
  Impl& m = *impl_;
  const Rig& s = *m.scene.source_rig;
  const Rig& rig = is_target ? *m.scene.target_rig : s;
  const size_t source_joints = static_cast<size_t>(m.scene.source->skeleton.joint_count());
  // Where to look: the ground below the source's pelvis, and the same point carried into the
  // target's canonical frame, on the target's floor (the target's pose may stay on the device). The
  // target's pelvis moves by the plan's root rule (retarget_frame): the source pelvis's horizontal
  // displacement from rest, rotated into the target's frame and scaled.
  glm::vec3 floor;
  if (!is_target) {
    floor = render::ground_below(std::span<const glm::mat4>(m.source_world.data() + k * source_joints, source_joints), s.armature.pelvis,
                                 s.frame.up);
  } else {
    const RetargetPlan& p = m.scene.work->plan;
    const glm::vec3 ps(m.source_world[k * source_joints + p.source_pelvis][3]);
    glm::vec3 displacement = ps - p.source_pelvis_rest;
    displacement -= p.source_up * glm::dot(displacement, p.source_up);
    floor = p.target_pelvis_rest - p.target_up * glm::dot(p.target_pelvis_rest, p.target_up);
    if (!p.root_rules.in_place) floor += (p.source_to_target * displacement) * (p.pelvis_ratio * p.root_rules.horizontal_scale);
    floor += p.target_up * p.target_floor;
    floor += m.target_shift[static_cast<size_t>(k)];
  }
  const float aspect = static_cast<float>(m.scene.cell_width) / static_cast<float>(m.scene.cell_height);
  render::Scene scene;
  // The view is centred on the body's middle along its length rather than on the ground below its
  // pelvis (a horse's or a stag's pelvis is at its back end), and a body longer than it is tall is
  // fitted across the image. Its length only: a T-posed character's arm span is not what it shows
  // while it moves.
  const render::Footprint& print = is_target ? m.target_footprint : m.source_footprint;
  const float extent = is_target ? m.target_extent : m.source_extent;
  floor += glm::normalize(rig.frame.forward) * print.center.x;
  const glm::vec2 fit = print.size.x > extent ? glm::vec2(print.size.x, 0.0f) : glm::vec2(0.0f);
  scene.camera = render::frame_camera(rig.frame, view, floor, extent, aspect, 0.12f, fit);
  scene.grid_center = floor;
  scene.grid_up = rig.frame.up;
  scene.grid_spacing = 0.25f * rig.frame.height;
  render::CharacterDraw draw;
  draw.character = is_target ? m.target_index : m.source_index;
  draw.pose = is_target ? m.target_slot(k) : k;
  draw.stick_color = is_target ? glm::vec3(0.1f, 0.35f, 0.8f) : glm::vec3(0.85f, 0.25f, 0.1f);
  scene.draws.push_back(draw);
  // The first render also runs the staged retarget.
  std::function<Status(VkCommandBuffer)> before;
  if (m.staged) before = [&](VkCommandBuffer cmd) { return m.retargeter->record(cmd); };
  render::Image image = m.renderer->render(scene, before).take();
  if (m.staged) {
    m.retargeter->collect().take();  // finishes the staged batch; its outputs are already in the pose buffer
    m.staged = false;
  }
  return image;
}

void PairRenderer::label(render::Image& image, int x, int y, int k, bool is_target) const {
  char text[96];
  std::snprintf(text, sizeof(text), "%s  t=%.2fs", is_target ? "target" : "source", time(k));
  render::draw_text(image, x + 4, y + 4, text, {20, 20, 20, 255}, 1);
}

render::Image PairRenderer::contact_sheet(std::span<const render::ViewAngle> views, const std::string& title) {
  const int n = frames(), w = impl_->scene.cell_width, h = impl_->scene.cell_height;
  const int header = title.empty() ? 0 : 22;
  render::Image sheet(n * 2 * w, header + static_cast<int>(views.size()) * h, {255, 255, 255, 255});
  if (!title.empty()) render::draw_text(sheet, 6, 4, title, {30, 30, 30, 255}, 2);
  for (size_t v = 0; v < views.size(); ++v) {
    const int y = header + static_cast<int>(v) * h;
    for (int k = 0; k < n; ++k) {
      for (int side = 0; side < 2; ++side) {
        const int x = (2 * k + side) * w;
        render::blit(sheet, cell(k, views[v], side == 1), x, y);
        label(sheet, x, y, k, side == 1);
        if (k == 0 && side == 0) render::draw_text(sheet, x + 4, y + 14, render::view_angle_name(views[v]), {90, 90, 90, 255}, 1);
      }
      // A separator between the frames.
      if (k > 0) render::fill_rect(sheet, 2 * k * w, y, 1, h, {170, 170, 170, 255});
    }
  }
  return sheet;
}

}  // namespace chainshift::cli

#endif  // CHAINSHIFT_WITH_RENDER
