// Images for the preview: PNG through stb_image / stb_image_write, comparison, and the 2D drawing a
// contact sheet needs (rectangles, blits, stb_easy_font's segment font rasterised as rectangles).
#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <string>

#include <stb_easy_font.h>
#include <stb_image.h>
#include <stb_image_write.h>

#include "chainshift/io.h"
#include "chainshift/render.h"

namespace chainshift::render {

Image::Image(int w, int h, glm::u8vec4 fill) : width(w), height(h), pixels(static_cast<size_t>(w) * h * 4) {
  for (size_t i = 0; i < pixels.size(); i += 4) std::memcpy(&pixels[i], &fill, 4);
}

glm::u8vec4 Image::at(int x, int y) const {
  const std::uint8_t* p = &pixels[(static_cast<size_t>(y) * width + x) * 4];
  return {p[0], p[1], p[2], p[3]};
}

void Image::set(int x, int y, glm::u8vec4 color) {
  if (x < 0 || y < 0 || x >= width || y >= height) return;
  std::memcpy(&pixels[(static_cast<size_t>(y) * width + x) * 4], &color, 4);
}

Status write_png(const std::string& path, const Image& image) {
  if (image.width <= 0 || image.height <= 0) return Error(path + ": cannot write an empty image", ErrorCode::kInvalidArgument);
  // Encoded in memory, then written through a temporary file and a rename: no partial PNG is left.
  std::string bytes;
  auto append = [](void* context, void* data, int size) { static_cast<std::string*>(context)->append(static_cast<const char*>(data), size); };
  if (!stbi_write_png_to_func(append, &bytes, image.width, image.height, 4, image.pixels.data(), image.width * 4))
    return Error(path + ": cannot encode the PNG image", ErrorCode::kIo);
  return io::write_file_atomically(path, bytes);
}

Result<Image> read_png(const std::string& path) {
  int w = 0, h = 0, channels = 0;
  unsigned char* data = stbi_load(path.c_str(), &w, &h, &channels, 4);
  if (!data) return Error(path + ": cannot read the image: " + (stbi_failure_reason() ? stbi_failure_reason() : "unknown"), ErrorCode::kIo);
  Image image;
  image.width = w;
  image.height = h;
  image.pixels.assign(data, data + static_cast<size_t>(w) * h * 4);
  stbi_image_free(data);
  return image;
}

ImageDifference compare_images(const Image& a, const Image& b, int tolerance) {
  ImageDifference d;
  if (a.width != b.width || a.height != b.height) {
    d.fraction_over = 1.0;
    d.max_difference = 255;
    return d;
  }
  size_t over = 0;
  const size_t n = static_cast<size_t>(a.width) * a.height;
  for (size_t i = 0; i < n; ++i) {
    int worst = 0;
    for (int c = 0; c < 4; ++c) worst = std::max(worst, std::abs(int(a.pixels[4 * i + c]) - int(b.pixels[4 * i + c])));
    d.max_difference = std::max(d.max_difference, worst);
    if (worst > tolerance) ++over;
  }
  d.fraction_over = n ? static_cast<double>(over) / static_cast<double>(n) : 0.0;
  return d;
}

void blit(Image& target, const Image& source, int x, int y) {
  for (int sy = 0; sy < source.height; ++sy) {
    const int ty = y + sy;
    if (ty < 0 || ty >= target.height) continue;
    const int x0 = std::max(0, -x), x1 = std::min(source.width, target.width - x);
    if (x1 <= x0) continue;
    std::memcpy(&target.pixels[(static_cast<size_t>(ty) * target.width + x + x0) * 4],
                &source.pixels[(static_cast<size_t>(sy) * source.width + x0) * 4], static_cast<size_t>(x1 - x0) * 4);
  }
}

void fill_rect(Image& target, int x, int y, int width, int height, glm::u8vec4 color) {
  for (int yy = std::max(0, y); yy < std::min(target.height, y + height); ++yy)
    for (int xx = std::max(0, x); xx < std::min(target.width, x + width); ++xx) target.set(xx, yy, color);
}

namespace {

// stb_easy_font's quads: 4 vertices of (x, y, z, rgba) each, axis-aligned rectangles.
struct FontVertex {
  float x, y, z;
  unsigned char color[4];
};

std::vector<FontVertex> font_quads(const std::string& text) {
  std::vector<char> buffer(text.begin(), text.end());
  buffer.push_back('\0');
  std::vector<FontVertex> quads(text.size() * 64 + 64);
  unsigned char white[4] = {255, 255, 255, 255};
  const int n = stb_easy_font_print(0, 0, buffer.data(), white, quads.data(), static_cast<int>(quads.size() * sizeof(FontVertex)));
  quads.resize(static_cast<size_t>(n) * 4);
  return quads;
}

}  // namespace

void draw_text(Image& target, int x, int y, const std::string& text, glm::u8vec4 color, int scale) {
  const std::vector<FontVertex> quads = font_quads(text);
  for (size_t q = 0; q + 3 < quads.size(); q += 4) {
    const float x0 = quads[q].x, y0 = quads[q].y, x1 = quads[q + 2].x, y1 = quads[q + 2].y;
    fill_rect(target, x + static_cast<int>(x0 * scale), y + static_cast<int>(y0 * scale), static_cast<int>((x1 - x0) * scale),
              static_cast<int>((y1 - y0) * scale), color);
  }
}

int text_width(const std::string& text, int scale) {
  std::vector<char> buffer(text.begin(), text.end());
  buffer.push_back('\0');
  return stb_easy_font_width(buffer.data()) * scale;
}

}  // namespace chainshift::render
