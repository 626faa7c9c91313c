// Preview renderer throughput: `render_bench [DATA_DIR] [--frames N] [--size N]`.
//
// cmu_01_01 retargeted onto the 67-joint rigify_human by the GPU retargeter straight into the
// renderer's pose buffer, then each frame rendered at 512x512 (palette pass, grid, skinned meshes,
// sticks, read-back of the image): preview frames per second, after a warm-up, against the same
// frames retargeted on the CPU and uploaded (the baseline, measured in the same run). Then the
// time `chainshift preview` takes for the main job's contact sheet (cmu_01_01 -> RobotExpressive,
// 6 frames x 2 views of 256x256), the whole command: reading, matching, retargeting, 24 renders,
// PNG writing.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <string>

#include "chainshift/device.h"
#include "chainshift/gpu.h"
#include "chainshift/io.h"
#include "chainshift/render.h"

using namespace chainshift;

namespace {

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

int main(int argc, char** argv) {
  std::string data = CHAINSHIFT_BENCH_DATA_DIR;
  int frames = 120, size = 512;
  for (int i = 1; i < argc; ++i) {
    if (!std::strcmp(argv[i], "--frames") && i + 1 < argc) frames = std::atoi(argv[++i]);
    else if (!std::strcmp(argv[i], "--size") && i + 1 < argc) size = std::atoi(argv[++i]);
    else data = argv[i];
  }
  try {
    const Character source = io::load_character(data + "/cmu_01_01.bvh").take();
    const Character target = io::load_character(data + "/rigify_human.glb").take();
    const Rig s = make_rig(source).take();
    const Rig t = make_rig(target).take();
    const ChainMapping mapping = match_chains(s, t);
    ClipWork work = prepare_clip(s, t, mapping, RetargetSettings{}, source.clips[0], "cmu_01_01.bvh", "rigify_human.glb").take();
    frames = std::min(frames, work.frames.frames);
    DenseClip clip;
    clip.joints = work.frames.joints;
    for (int f = 0; f < frames; ++f) {
      clip.times.push_back(work.frames.times[f]);
      const auto pose = work.frames.frame(f);
      clip.local.insert(clip.local.end(), pose.begin(), pose.end());
      clip.ancestor_world.push_back(work.frames.ancestor_world[f]);
    }
    clip.frames = frames;

    gpu::ContextOptions co;
    co.graphics = true;
    gpu::Context context = gpu::Context::create(co).take();
    gpu::VulkanRetargeter retargeter = gpu::VulkanRetargeter::create(context).take();
    render::RendererOptions ro;
    ro.width = ro.height = size;
    render::Renderer renderer = render::Renderer::create(context, ro).take();
    const io::CharacterMeshes meshes = io::read_meshes(target).take();
    size_t triangles = 0;
    for (const auto& p : meshes.primitives) triangles += p.indices.size() / 3;
    const int on_gpu = renderer.add_character(target.skeleton, meshes).take();
    const int on_cpu = renderer.add_character(target.skeleton, meshes).take();
    std::printf("render_bench on %s: %s (%d joints, %zu triangles), %d frames of cmu_01_01, %dx%d, %d samples\n",
                context.device_name().c_str(), "rigify_human", target.skeleton.joint_count(), triangles, frames, size, size,
                renderer.samples());

    const std::vector<glm::mat4> world = world_transforms(source.skeleton, clip);
    auto scene_for = [&](int character, int f) {
      render::Scene scene;
      const size_t n = static_cast<size_t>(source.skeleton.joint_count());
      const glm::vec3 floor = render::ground_below(std::span<const glm::mat4>(world.data() + f * n, n), s.armature.pelvis, s.frame.up);
      const glm::vec3 target_floor = t.frame.origin + glm::transpose(t.frame.rotation) * (s.frame.point(floor) * t.frame.height);
      scene.camera = render::frame_camera(t.frame, render::ViewAngle::kThreeQuarter, target_floor, render::mesh_extent(meshes, t.frame), 1.0f);
      scene.grid_center = target_floor;
      scene.grid_up = t.frame.up;
      scene.grid_spacing = 0.25f * t.frame.height;
      render::CharacterDraw d;
      d.character = character;
      d.pose = f;
      d.sticks = true;
      scene.draws.push_back(d);
      return scene;
    };

    // GPU: one retarget of every frame into the pose buffer, recorded before the first render.
    const int plan = retargeter.add_plan(work.plan).take();
    if (!retargeter.on_gpu(plan)) std::printf("note: the plan runs on the CPU: %s\n", retargeter.fallback_reason(plan).c_str());
    renderer.reserve_poses(on_gpu, frames).take();
    const std::vector<gpu::Job> jobs = {{plan, &clip, 0, frames}};
    const int warm = std::min(10, frames);
    for (int f = 0; f < warm; ++f) (void)renderer.render(scene_for(on_gpu, f)).take();  // warm-up (pipelines, caches)
    auto t0 = std::chrono::steady_clock::now();
    if (retargeter.on_gpu(plan)) {
      retargeter.stage(jobs, renderer.pose_output(on_gpu)).take();
      (void)renderer.render(scene_for(on_gpu, 0), [&](VkCommandBuffer cmd) { return retargeter.record(cmd); }).take();
      retargeter.collect().take();
    } else {
      renderer.upload_clip(on_gpu, retargeter.run(jobs).take()[0]).take();
      (void)renderer.render(scene_for(on_gpu, 0)).take();
    }
    for (int f = 1; f < frames; ++f) (void)renderer.render(scene_for(on_gpu, f)).take();
    const double gpu_ms = ms_since(t0);

    // Baseline: the CPU retargets every frame, the host uploads them, the same renders.
    t0 = std::chrono::steady_clock::now();
    renderer.upload_clip(on_cpu, retarget_clip(work.plan, clip).take()).take();
    for (int f = 0; f < frames; ++f) (void)renderer.render(scene_for(on_cpu, f)).take();
    const double cpu_ms = ms_since(t0);
    std::printf("preview frames, GPU retarget in place: %8.1f frames/s (%.2f ms per frame, retarget included)\n", frames * 1000.0 / gpu_ms,
                gpu_ms / frames);
    std::printf("preview frames, CPU retarget + upload: %8.1f frames/s (%.2f ms per frame)   ratio GPU/CPU path %.2fx\n",
                frames * 1000.0 / cpu_ms, cpu_ms / frames, cpu_ms / gpu_ms);

    // The contact sheet of the main job, the whole command.
    const std::string out = (std::filesystem::temp_directory_path() / "chainshift_render_bench_sheet.png").string();
    const std::string command = std::string(CHAINSHIFT_EXE) + " preview " + data + "/cmu_01_01.bvh " + data + "/RobotExpressive.glb -o " +
                                out + " >/dev/null 2>&1";
    t0 = std::chrono::steady_clock::now();
    const int rc = std::system(command.c_str());
    const double sheet_ms = ms_since(t0);
    std::filesystem::remove(out);
    if (rc != 0) {
      std::fprintf(stderr, "render_bench: '%s' failed (%d)\n", command.c_str(), rc);
      return 1;
    }
    std::printf("contact sheet, chainshift preview cmu_01_01 -> RobotExpressive (6 frames x 2 views, 256x256): %.0f ms\n", sheet_ms);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "render_bench: %s\n", e.what());
    return 1;
  }
  return 0;
}
