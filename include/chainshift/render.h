// The offscreen preview renderer (chainshift_render): skinned glTF meshes, bone sticks and a ground
// grid drawn with Vulkan into an RGBA8 image, on a gpu::Context, the same device the retargeter
// runs on. A client of the libraries (core never sees it).
//
// Flow: Renderer::create(context) --> add_character(skeleton, meshes) uploads meshes and tables
//       --> poses: upload_clip() from the CPU, or pose_output() as a VulkanRetargeter's HostOutput
//           (the retargeter writes the target's local transforms straight into the renderer's pose
//           buffer; nothing goes through the host)
//       --> render(scene) runs forward kinematics into the joint palette (a compute pass,
//           shaders/render/pose_palette.comp), then draws; the image is read back.
//
// Units: world units of each character's file; the camera is framed from its canonical frame.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include <glm/glm.hpp>
#include <vulkan/vulkan.h>

#include "chainshift/canonical.h"
#include "chainshift/clip.h"
#include "chainshift/error.h"
#include "chainshift/gpu.h"
#include "chainshift/io.h"

namespace chainshift::render {

// ---- Images ----

// 8-bit RGBA (sRGB-encoded), rows top to bottom, width * height * 4 bytes.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> pixels;

  Image() = default;
  Image(int w, int h, glm::u8vec4 fill = {0, 0, 0, 255});
  glm::u8vec4 at(int x, int y) const;
  void set(int x, int y, glm::u8vec4 color);
};

// Written atomically (a temporary file in the same folder, then a rename). Error naming the path.
Status write_png(const std::string& path, const Image& image);
Result<Image> read_png(const std::string& path);

// Pixels whose largest channel difference exceeds `tolerance` (0..255), and the largest difference.
// Images of different sizes differ everywhere (fraction 1).
struct ImageDifference {
  double fraction_over = 0.0;
  int max_difference = 0;
};
ImageDifference compare_images(const Image& a, const Image& b, int tolerance);

// 2D drawing for contact sheets: copy `source` into `target` at (x, y) (clipped); a filled
// rectangle; text in a built-in bitmap font (stb_easy_font, ASCII 32..126), `scale` pixels per
// font unit, its top-left at (x, y). text_width gives the drawn width in pixels.
void blit(Image& target, const Image& source, int x, int y);
void fill_rect(Image& target, int x, int y, int width, int height, glm::u8vec4 color);
void draw_text(Image& target, int x, int y, const std::string& text, glm::u8vec4 color, int scale = 1);
int text_width(const std::string& text, int scale = 1);

// ---- Camera ----

enum class ViewAngle { kFront, kSide, kThreeQuarter };
const char* view_angle_name(ViewAngle angle);  // "front", "side", "three-quarter"

struct Camera {
  glm::vec3 eye{0, 1, 3}, target{0, 1, 0}, up{0, 1, 0};
  float fov_y = 0.6f;  // radians
  float near_plane = 0.01f, far_plane = 100.0f;
  glm::mat4 view_projection(float aspect) const;  // Vulkan clip space (y down, depth 0..1)
};

// A camera that sees a character `extent` tall (world units; <= 0: the canonical frame's height)
// standing on the ground at `floor` (a world point below it), from the front (along forward), the
// side (along left) or three-quarter (between), a little from above, with `margin` (fraction of
// the extent) above and below. `aspect` = width / height of the image.
// `footprint`: the character's length along forward and width along left (world units; Footprint):
// a body longer than it is tall (a horse, a sauropod) is fitted across the image too. Zero: the
// height alone decides, as for an upright character.
Camera frame_camera(const CanonicalFrame& frame, ViewAngle angle, const glm::vec3& floor, float extent, float aspect,
                    float margin = 0.12f, const glm::vec2& footprint = glm::vec2(0.0f));

// A character's horizontal footprint in the bind pose, over its meshes' vertices (without meshes:
// its deforming joints, or all of them where none is marked):
// `size` its length along the frame's forward and width along left, `center` the footprint's centre
// minus joint `pelvis`'s position, along forward and left (world units). A camera aimed at the ground
// below the pelvis moves by `center` to have the whole body in view.
struct Footprint {
  glm::vec2 size{0.0f}, center{0.0f};
};
Footprint footprint(const Skeleton& skeleton, const io::CharacterMeshes& meshes, const CanonicalFrame& frame, int pelvis);

// How tall the meshes stand in the bind pose along the frame's up (world units; 0 without meshes):
// a character's body may reach well above its highest joint (RobotExpressive's head).
float mesh_extent(const io::CharacterMeshes& meshes, const CanonicalFrame& frame);

// The point on the ground below joint `joint` of a posed skeleton (`world`: its joints' world
// transforms, local_to_world): at the level of the pose's lowest joint along `up`.
glm::vec3 ground_below(std::span<const glm::mat4> world, int joint, const glm::vec3& up);

// ---- Renderer ----

struct RendererOptions {
  int width = 512, height = 512;
  int samples = 4;  // MSAA samples (1, 2, 4, 8); lowered to what the device supports
  glm::vec3 background{0.93f, 0.94f, 0.96f};  // linear RGB
  // The picture's format: VK_FORMAT_R8G8B8A8_SRGB, or VK_FORMAT_B8G8R8A8_SRGB for a window whose
  // swapchain images are BGRA (record() and a copy of picture() into them). render() returns RGBA
  // either way.
  VkFormat format = VK_FORMAT_R8G8B8A8_SRGB;
};

// What to draw of one character in a scene.
struct CharacterDraw {
  int character = 0;   // add_character index
  int pose = 0;        // pose slot (upload_clip frame, or retargeter output frame)
  bool mesh = true;    // the skinned meshes (a character without meshes draws sticks instead)
  bool sticks = false; // bone sticks (drawn over the mesh)
  glm::vec3 stick_color{0.85f, 0.25f, 0.1f};  // linear RGB
  float stick_width_px = 0;  // 0: 1/100 of the image height, at least 3
};

struct Scene {
  Camera camera;
  std::vector<CharacterDraw> draws;  // each character at most once per scene
  // Ground grid: a square of `grid_lines` lines each way, `grid_spacing` apart, centred on
  // grid_center in the plane through it perpendicular to grid_up. grid_spacing <= 0: no grid.
  glm::vec3 grid_center{0.0f}, grid_up{0, 1, 0};
  float grid_spacing = 0.0f;
  int grid_lines = 21;
  glm::vec3 light_direction{0.4f, 0.8f, 0.45f};  // world, towards the light; normalised here
};

// The renderer. Move-only; destroy it before its context. Not thread-safe; one render at a time.
class Renderer {
 public:
  // Pipelines, render targets and read-back buffer for width x height images. Errors: a context
  // whose queue family has no graphics (create it with ContextOptions::graphics), a Vulkan failure.
  static Result<Renderer> create(gpu::Context& context, const RendererOptions& options = {});
  Renderer(Renderer&&) noexcept;
  Renderer& operator=(Renderer&&) noexcept;
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;
  ~Renderer();

  // Uploads a character: the skeleton's parents and world-space inverse bind matrices, its meshes
  // (io::read_meshes; empty for a BVH: drawn as sticks) and their base colour textures (PNG or
  // JPEG, decoded here; an undecodable image draws untextured). Returns its index. Errors: over
  // 256 joints, a Vulkan failure.
  Result<int> add_character(const Skeleton& skeleton, const io::CharacterMeshes& meshes);
  int joint_count(int character) const;

  // Makes room for `poses` pose slots of the character (keeps nothing of the old ones, and replaces
  // the buffer: call it before taking pose_output() for a retargeter's stage()).
  Status reserve_poses(int character, int poses);
  // CPU upload: frame f of `clip` into slot f (reserve_poses(clip.frames) first if needed). Each
  // frame's ancestor_world is folded into the root, so an animated ancestor shows.
  Status upload_clip(int character, const DenseClip& clip);
  // The pose slots as a retargeter's output range: VulkanRetargeter::stage(jobs, pose_output(c))
  // writes frame f of the batch (one job of this character's plan) into slot f, on the device.
  gpu::HostOutput pose_output(int character) const;

  // Renders one image. `record_before` (may be empty) records into the same command buffer before
  // the palette pass, e.g. VulkanRetargeter::record: the palette then reads what it wrote, in the
  // same submission. Errors: an unknown character or pose slot, a character drawn twice, a Vulkan
  // failure (or the Error record_before returns).
  Result<Image> render(const Scene& scene, const std::function<Status(VkCommandBuffer)>& record_before = {});

  // For a window that composes its frame on the device: records what render() draws (the palette
  // pass and the render pass) into `cmd`, which the caller submits; nothing is read back. After
  // those commands picture() holds the image (width x height, RendererOptions::format, layout
  // VK_IMAGE_LAYOUT_TRANSFER_SRC_OPTIMAL, its writes made visible to transfer reads by the render
  // pass), for the caller to copy in the same command buffer. The grid's vertices are written from
  // the host: every earlier submission of this renderer's commands must have completed. Errors: as
  // render() (nothing is recorded).
  Status record(const Scene& scene, VkCommandBuffer cmd);
  VkImage picture() const;

  int width() const;
  int height() const;
  int samples() const;

  struct Impl;

 private:
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace chainshift::render
