// The preview renderer on lavapipe with the validation layer on (any validation message fails a
// test): known poses of CesiumMan and RobotExpressive against stored reference images, a BVH drawn
// as sticks, the GPU retargeter's palette against the CPU reference's, the glTF mesh reader, and
// `chainshift preview`'s contact sheet sizes.
//
// Reference images: tests/data/render/*.png. CHAINSHIFT_UPDATE_RENDER_REFERENCES=1 writes them
// again (then look at them before committing). A comparison allows kTolerance per channel (0..255)
// on all but kAllowedFraction of the pixels: lavapipe is deterministic on one machine, but another
// LLVM or Mesa version may round an edge sample or a texel differently.
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <optional>
#include <string>
#include <sys/wait.h>

#include <gtest/gtest.h>

#include "../loaded_rig.h"
#include "../test_files.h"
#include "../test_util.h"
#include "chainshift/device.h"
#include "chainshift/gpu.h"
#include "chainshift/io.h"
#include "chainshift/render.h"

namespace chainshift {
namespace {

using testing::data_path;

constexpr int kTolerance = 24;              // per channel, out of 255
constexpr double kAllowedFraction = 0.005;  // of the pixels may differ by more
constexpr int kSize = 192;

std::atomic<int> g_validation_messages{0};

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

struct Shared {
  std::optional<gpu::Context> context;
  std::optional<render::Renderer> renderer;
  std::string error;
};

Shared& shared() {
  static Shared s;
  static bool tried = false;
  if (!tried) {
    tried = true;
    gpu::ContextOptions o;
    o.validation = true;
    o.graphics = true;
    o.on_validation_message = [](const std::string&) { ++g_validation_messages; };
    if (const char* name = std::getenv("CHAINSHIFT_GPU_DEVICE")) o.device_name_contains = name;
    auto c = gpu::Context::create(o);
    if (!c) {
      s.error = c.error().what();
      return s;
    }
    s.context.emplace(std::move(c).take());
    render::RendererOptions ro;
    ro.width = ro.height = kSize;
    auto r = render::Renderer::create(*s.context, ro);
    if (!r) {
      s.error = r.error().what();
      s.context.reset();
      return s;
    }
    s.renderer.emplace(std::move(r).take());
  }
  return s;
}

class RenderEnvironment : public ::testing::Environment {
 public:
  void TearDown() override {
    Shared& s = shared();
    const int before = g_validation_messages.load();
    s.renderer.reset();
    s.context.reset();
    EXPECT_EQ(g_validation_messages.load(), before) << "validation messages while destroying the device";
  }
};
[[maybe_unused]] const auto* const g_environment = ::testing::AddGlobalTestEnvironment(new RenderEnvironment);

class Render : public ::testing::Test {
 protected:
  void SetUp() override {
    Shared& s = shared();
    if (!s.renderer) {
      if (in_ci()) FAIL() << "CI=true and no usable Vulkan device: " << s.error;
      GTEST_SKIP() << "Vulkan unavailable, render test skipped: " << s.error << " (CI=true makes this a failure)";
    }
    before_ = g_validation_messages.load();
  }
  void TearDown() override {
    if (!shared().renderer) return;
    EXPECT_EQ(g_validation_messages.load(), before_) << "Vulkan validation messages (printed above)";
  }
  gpu::Context& context() { return *shared().context; }
  render::Renderer& renderer() { return *shared().renderer; }

  // Compares with tests/data/render/<name>.png (or writes it when asked), and keeps what was
  // rendered beside the build for a look when it fails.
  void expect_matches_reference(const render::Image& image, const std::string& name) {
    const std::string reference = data_path("render/" + name + ".png");
    const char* update = std::getenv("CHAINSHIFT_UPDATE_RENDER_REFERENCES");
    if (update && std::string(update) == "1") {
      std::filesystem::create_directories(std::filesystem::path(reference).parent_path());
      ASSERT_TRUE(render::write_png(reference, image).ok());
      std::printf("wrote %s\n", reference.c_str());
      return;
    }
    const std::string actual = (std::filesystem::temp_directory_path() / ("chainshift_render_" + name + ".png")).string();
    ASSERT_TRUE(render::write_png(actual, image).ok());
    auto stored = render::read_png(reference);
    ASSERT_TRUE(stored.ok()) << stored.error().what();
    const render::ImageDifference d = render::compare_images(image, stored.value(), kTolerance);
    std::printf("%s: %.4f %% of the pixels differ by more than %d, largest difference %d\n", name.c_str(), d.fraction_over * 100,
                kTolerance, d.max_difference);
    EXPECT_LE(d.fraction_over, kAllowedFraction) << name << ": " << d.fraction_over * 100 << " % of the pixels differ by more than "
                                                 << kTolerance << " (largest " << d.max_difference << "); rendered: " << actual;
  }

 private:
  int before_ = 0;
};

// Pixels that are not the background (the clear colour, within 3).
double coverage(const render::Image& image) {
  const glm::u8vec4 bg = image.at(0, 0);
  size_t n = 0;
  for (int y = 0; y < image.height; ++y)
    for (int x = 0; x < image.width; ++x) {
      const glm::u8vec4 p = image.at(x, y);
      if (std::abs(p.r - bg.r) > 3 || std::abs(p.g - bg.g) > 3 || std::abs(p.b - bg.b) > 3) ++n;
    }
  return static_cast<double>(n) / (static_cast<double>(image.width) * image.height);
}

// One character posed at `time` of its clip `clip`, seen from `angle`, framed on its pelvis.
render::Image render_pose(render::Renderer& r, const testing::Loaded& l, int index, float extent, int clip, float time,
                          render::ViewAngle angle, bool sticks) {
  const float times[1] = {time};
  const DenseClip pose = sample_dense(l.character.skeleton, l.character.clips[clip], times);
  EXPECT_TRUE(r.upload_clip(index, pose).ok());
  const std::vector<glm::mat4> world = world_transforms(l.character.skeleton, pose);
  const glm::vec3 floor = render::ground_below(world, l.rig.armature.pelvis, l.rig.frame.up);
  render::Scene scene;
  scene.camera = render::frame_camera(l.rig.frame, angle, floor, std::max(l.rig.frame.height, extent), 1.0f);
  scene.grid_center = floor;
  scene.grid_up = l.rig.frame.up;
  scene.grid_spacing = 0.25f * l.rig.frame.height;
  render::CharacterDraw draw;
  draw.character = index;
  draw.sticks = sticks;
  scene.draws.push_back(draw);
  auto image = r.render(scene);
  EXPECT_TRUE(image.ok()) << image.error().what();
  return image.ok() ? image.value() : render::Image();
}

TEST(RenderMeshes, CesiumManHasOneTexturedSkinnedPrimitive) {
  const Character c = io::load_character(data_path("cesiumman/CesiumMan.gltf")).take();
  const io::CharacterMeshes m = io::read_meshes(c).take();
  ASSERT_EQ(m.primitives.size(), 1u);
  const io::MeshPrimitive& p = m.primitives[0];
  EXPECT_GT(p.positions.size(), 3000u);
  EXPECT_EQ(p.uvs.size(), p.positions.size());
  EXPECT_EQ(p.indices.size() % 3, 0u);
  ASSERT_GE(p.texture, 0);
  EXPECT_FALSE(m.images[p.texture].bytes.empty());
  for (size_t v = 0; v < p.positions.size(); ++v) {
    const glm::vec4 w = p.weights[v];
    ASSERT_NEAR(w.x + w.y + w.z + w.w, 1.0f, 1e-4f) << "vertex " << v;
    for (int k = 0; k < 4; ++k) ASSERT_LT(p.joints[v][k], static_cast<unsigned>(c.skeleton.joint_count()));
  }
  // Bind-pose world space: the mesh stands where the skeleton does (CesiumMan is about 1.5 m tall).
  float low = 1e9f, high = -1e9f;
  for (const glm::vec3& q : p.positions) low = std::min(low, q.y), high = std::max(high, q.y);
  // The head reaches above the highest joint: the mesh is 1.0 to 1.5 times the joints' height.
  EXPECT_GT(high - low, rest_height(c.skeleton));
  EXPECT_LT(high - low, 1.5f * rest_height(c.skeleton));
}

// A body longer than it is tall (issue 11: the Quaternius animals) is fitted across the image: every
// joint and mesh vertex of the Horse in its bind pose lands inside the picture in the side and
// three-quarter views of a square cell, once the camera knows the footprint; with the height alone,
// its head and tail fell outside the side view.
TEST(RenderCamera, ALongBodyFitsAcrossTheImage) {
  const auto horse = testing::load("quaternius/Horse.glb");
  const Skeleton& k = horse->character.skeleton;
  const io::CharacterMeshes meshes = io::read_meshes(horse->character).take();
  const CanonicalFrame& frame = horse->rig.frame;
  const render::Footprint print = render::footprint(k, meshes, frame, horse->rig.armature.pelvis);
  EXPECT_GT(print.size.x, 1.2f * frame.height) << "the Horse is longer than it is tall";
  const float extent = std::max(frame.height, render::mesh_extent(meshes, frame));
  const glm::vec3 pelvis(k.bind_world[static_cast<size_t>(horse->rig.armature.pelvis)][3]);
  glm::vec3 floor = pelvis - frame.up * glm::dot(pelvis - frame.origin, frame.up);
  auto outside = [&](const render::Camera& c) {
    const glm::mat4 vp = c.view_projection(1.0f);
    int out = 0;
    auto test = [&](const glm::vec3& p) {
      const glm::vec4 q = vp * glm::vec4(p, 1.0f);
      out += std::abs(q.x / q.w) > 1.0f || std::abs(q.y / q.w) > 1.0f;
    };
    for (const auto& m : k.bind_world) test(glm::vec3(m[3]));
    for (const auto& p : meshes.primitives)
      for (const glm::vec3& v : p.positions) test(v);
    return out;
  };
  for (const render::ViewAngle angle : {render::ViewAngle::kSide, render::ViewAngle::kThreeQuarter}) {
    const glm::vec3 centred = floor + glm::normalize(frame.forward) * print.center.x + glm::normalize(frame.left) * print.center.y;
    EXPECT_EQ(outside(render::frame_camera(frame, angle, centred, extent, 1.0f, 0.12f, print.size)), 0) << render::view_angle_name(angle);
  }
  EXPECT_GT(outside(render::frame_camera(frame, render::ViewAngle::kSide, floor, extent, 1.0f)), 0) << "the height alone cuts it off";
}

TEST(RenderMeshes, BvhHasNone) {
  const Character c = io::load_character(data_path("cmu_01_01.bvh")).take();
  EXPECT_TRUE(io::read_meshes(c).take().primitives.empty());
}

TEST_F(Render, CesiumManKnownPose) {
  const auto l = testing::load("cesiumman/CesiumMan.gltf");
  const io::CharacterMeshes meshes = io::read_meshes(l->character).take();
  const int index = renderer().add_character(l->character.skeleton, meshes).take();
  const render::Image image = render_pose(renderer(), *l, index, render::mesh_extent(meshes, l->rig.frame), 0, 0.5f, render::ViewAngle::kThreeQuarter, false);
  ASSERT_EQ(image.width, kSize);
  EXPECT_GT(coverage(image), 0.08);  // the body and the grid, not an empty frame
  expect_matches_reference(image, "cesiumman_walk_0.5s_three_quarter");
}

TEST_F(Render, RobotExpressiveKnownPoseWithSticks) {
  const auto l = testing::load("RobotExpressive.glb");
  const io::CharacterMeshes meshes = io::read_meshes(l->character).take();
  const int index = renderer().add_character(l->character.skeleton, meshes).take();
  const int clip = l->character.find_clip("Dance");
  ASSERT_GE(clip, 0);
  const render::Image image = render_pose(renderer(), *l, index, render::mesh_extent(meshes, l->rig.frame), clip, 0.6f, render::ViewAngle::kFront, true);
  EXPECT_GT(coverage(image), 0.08);
  expect_matches_reference(image, "robot_dance_0.6s_front_sticks");
}

TEST_F(Render, BvhDrawsAsSticks) {
  const auto l = testing::load("cmu_01_01.bvh");
  const int index = renderer().add_character(l->character.skeleton, io::read_meshes(l->character).take()).take();
  const render::Image image = render_pose(renderer(), *l, index, 0.0f, 0, 3.0f, render::ViewAngle::kSide, false);
  const double c = coverage(image);
  EXPECT_GT(c, 0.01);
  EXPECT_LT(c, 0.6);
  expect_matches_reference(image, "cmu_01_01_3s_side_sticks");
}

TEST_F(Render, BadDrawsAreErrors) {
  render::Scene scene;
  scene.draws.push_back({});
  scene.draws[0].character = 1000;
  EXPECT_FALSE(renderer().render(scene).ok());
}

// A renderer whose picture is BGRA (a window's swapchain order, for record() and a plain copy of
// picture()) draws the same pixels: render() reads them back as RGBA, byte for byte those of the
// RGBA renderer. Any other format is refused.
TEST_F(Render, BgraPictureRendersTheSamePixels) {
  const auto l = testing::load("cesiumman/CesiumMan.gltf");
  const io::CharacterMeshes meshes = io::read_meshes(l->character).take();
  render::RendererOptions ro;
  ro.width = ro.height = kSize;
  ro.format = VK_FORMAT_B8G8R8A8_SRGB;
  render::Renderer bgra = render::Renderer::create(context(), ro).take();
  const float extent = render::mesh_extent(meshes, l->rig.frame);
  const int a = renderer().add_character(l->character.skeleton, meshes).take();
  const int b = bgra.add_character(l->character.skeleton, meshes).take();
  const render::Image rgba_image = render_pose(renderer(), *l, a, extent, 0, 0.5f, render::ViewAngle::kThreeQuarter, false);
  const render::Image bgra_image = render_pose(bgra, *l, b, extent, 0, 0.5f, render::ViewAngle::kThreeQuarter, false);
  ASSERT_EQ(bgra_image.width, kSize);
  EXPECT_GT(coverage(bgra_image), 0.08);
  EXPECT_TRUE(bgra_image.pixels == rgba_image.pixels);
  ro.format = VK_FORMAT_R8G8B8A8_UNORM;
  const auto refused = render::Renderer::create(context(), ro);
  ASSERT_FALSE(refused.ok());
  EXPECT_NE(std::string(refused.error().what()).find("VK_FORMAT_B8G8R8A8_SRGB"), std::string::npos);
}

// The retargeter writes the target's poses into the renderer's pose buffer on the device; the same
// frames retargeted on the CPU and uploaded render the same image (the two backends agree to 1e-4
// of height, well under a pixel at this size: an edge pixel may change).
TEST_F(Render, GpuPaletteRendersLikeTheCpuReference) {
  const auto source = testing::load("cmu_01_01.bvh");
  const auto target = testing::load("RobotExpressive.glb");
  const ChainMapping mapping = match_chains(source->rig, target->rig);
  const Clip& clip = source->character.clips[0];
  ClipWork work = prepare_clip(source->rig, target->rig, mapping, RetargetSettings{}, clip, "cmu_01_01.bvh", "RobotExpressive.glb").take();
  // Four frames over the clip.
  DenseClip frames;
  frames.joints = work.frames.joints;
  for (int f : {0, 700, 1400, 2100}) {
    ASSERT_LT(f, work.frames.frames);
    frames.times.push_back(work.frames.times[f]);
    const auto pose = work.frames.frame(f);
    frames.local.insert(frames.local.end(), pose.begin(), pose.end());
    frames.ancestor_world.push_back(work.frames.ancestor_world[f]);
    ++frames.frames;
  }
  const DenseClip cpu = retarget_clip(work.plan, frames).take();

  auto retargeter = gpu::VulkanRetargeter::create(context()).take();
  const int plan = retargeter.add_plan(work.plan).take();
  ASSERT_TRUE(retargeter.on_gpu(plan)) << retargeter.fallback_reason(plan);
  const io::CharacterMeshes meshes = io::read_meshes(target->character).take();
  const int on_gpu = renderer().add_character(target->character.skeleton, meshes).take();
  const int on_cpu = renderer().add_character(target->character.skeleton, meshes).take();
  ASSERT_TRUE(renderer().reserve_poses(on_gpu, frames.frames).ok());
  ASSERT_TRUE(renderer().upload_clip(on_cpu, cpu).ok());
  ASSERT_TRUE(retargeter.stage({{plan, &frames, 0, frames.frames}}, renderer().pose_output(on_gpu)).ok());

  const std::vector<glm::mat4> world = world_transforms(target->character.skeleton, cpu);
  for (int f = 0; f < frames.frames; ++f) {
    const size_t joints = static_cast<size_t>(target->character.skeleton.joint_count());
    const glm::vec3 floor =
        render::ground_below(std::span<const glm::mat4>(world.data() + f * joints, joints), target->rig.armature.pelvis, target->rig.frame.up);
    render::Scene scene;
    scene.camera = render::frame_camera(target->rig.frame, render::ViewAngle::kThreeQuarter, floor,
                                        render::mesh_extent(meshes, target->rig.frame), 1.0f);
    render::CharacterDraw draw;
    draw.pose = f;
    draw.sticks = true;
    draw.character = on_gpu;
    scene.draws = {draw};
    std::function<Status(VkCommandBuffer)> record;
    if (f == 0) record = [&](VkCommandBuffer cmd) { return retargeter.record(cmd); };
    auto gpu_image = renderer().render(scene, record);
    ASSERT_TRUE(gpu_image.ok()) << gpu_image.error().what();
    if (f == 0) {
      ASSERT_TRUE(retargeter.collect().ok());
    }
    scene.draws[0].character = on_cpu;
    auto cpu_image = renderer().render(scene);
    ASSERT_TRUE(cpu_image.ok()) << cpu_image.error().what();
    EXPECT_GT(coverage(cpu_image.value()), 0.05) << "frame " << f;
    // Per channel 24 of 255 on all but 0.1 % of the pixels (a sub-pixel shift of an edge).
    const render::ImageDifference d = render::compare_images(gpu_image.value(), cpu_image.value(), kTolerance);
    const render::ImageDifference any = render::compare_images(gpu_image.value(), cpu_image.value(), 0);
    std::printf("frame %d: GPU vs CPU palette: %.4f %% of the pixels differ at all, %.4f %% by more than %d, largest %d\n", f,
                any.fraction_over * 100, d.fraction_over * 100, kTolerance, d.max_difference);
    EXPECT_LE(d.fraction_over, 0.001) << "frame " << f << ": " << d.fraction_over * 100 << " % differ, largest " << d.max_difference;
  }
}

// ---- the command ----

int run(const std::string& args) {
  const std::string cmd = std::string(CHAINSHIFT_EXE) + " " + args + " >/dev/null 2>&1";
  const int status = std::system(cmd.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST_F(Render, PreviewWritesAContactSheetOfTheAskedSize) {
  const std::string out = (std::filesystem::temp_directory_path() / "chainshift_preview_test.png").string();
  std::filesystem::remove(out);
  ASSERT_EQ(run("preview " + data_path("cmu_01_01.bvh") + " " + data_path("RobotExpressive.glb") + " --frames 3 --size 96x128 -o " + out), 0);
  const render::Image sheet = render::read_png(out).take();
  // 3 frames x (source, target) across, a 22-pixel title and two views down.
  EXPECT_EQ(sheet.width, 3 * 2 * 96);
  EXPECT_EQ(sheet.height, 22 + 2 * 128);
  EXPECT_GT(coverage(sheet), 0.05);
  std::filesystem::remove(out);
}

// OUT.gif and OUT.mp4 through ffmpeg (skipped without it, a failure under CI=true).
TEST_F(Render, PreviewWritesAnimations) {
  if (std::system("command -v ffmpeg >/dev/null 2>&1") != 0) {
    if (in_ci()) FAIL() << "CI=true and ffmpeg is not installed (scripts/setup.sh installs it)";
    GTEST_SKIP() << "ffmpeg not installed";
  }
  const std::string inputs = data_path("cmu_01_01.bvh") + " " + data_path("RobotExpressive.glb");
  for (const std::string ext : {".gif", ".mp4"}) {
    const std::string out = (std::filesystem::temp_directory_path() / ("chainshift_preview_test" + ext)).string();
    std::filesystem::remove(out);
    ASSERT_EQ(run("preview " + inputs + " --frames 5 --size 64x64 -o " + out), 0) << ext;
    ASSERT_TRUE(std::filesystem::exists(out)) << out;
    const std::string head = testing::read_all(out).substr(0, 12);
    if (ext == ".gif") {
      EXPECT_EQ(head.substr(0, 6), "GIF89a");
    } else {
      EXPECT_EQ(head.substr(4, 4), "ftyp");
    }
    std::filesystem::remove(out);
  }
}

TEST_F(Render, PreviewUsageErrors) {
  const std::string out = (std::filesystem::temp_directory_path() / "chainshift_preview_usage.png").string();
  const std::string inputs = data_path("cmu_01_01.bvh") + " " + data_path("RobotExpressive.glb");
  EXPECT_EQ(run("preview " + inputs + " --size 12 -o " + out), 2);
  EXPECT_EQ(run("preview " + inputs + " --frames 0 -o " + out), 2);
  EXPECT_EQ(run("preview " + inputs + " -o " + out + ".jpg"), 2);
  EXPECT_EQ(run("preview " + data_path("missing.bvh") + " " + data_path("RobotExpressive.glb") + " -o " + out), 1);
  EXPECT_FALSE(std::filesystem::exists(out));
}

}  // namespace
}  // namespace chainshift
