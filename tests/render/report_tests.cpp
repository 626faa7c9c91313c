// `chainshift bake --report DIR` (issue 17, item 3): the page has one row per job, names the
// chains of each mapping, every image it shows is a PNG in DIR, names are HTML-escaped and file
// names sanitised, an interrupted bake still writes the page of its finished jobs; and the page
// loads in headless Chromium (Debian's `chromium`) without console errors, with every image
// loaded, and a screenshot of it is taken.
//
// How Chromium is checked (the page itself has no script):
// - console errors: Chromium runs headless on the page with --enable-logging=stderr; a console
//   error ("Uncaught ...", a resource that failed to load: "Failed to load resource", net::ERR_*)
//   is logged there as a CONSOLE line, and the test fails on any such line (a missing image on a
//   file:// page logs nothing, hence the next check);
// - images: a test-only page beside the report (never in DIR) loads the report in an iframe and,
//   once everything has loaded, writes each image's state (complete, naturalWidth) into its own DOM,
//   which --dump-dom prints (file pages may read one another with --allow-file-access-from-files);
// - the screenshot: --screenshot at a fixed window size, read back and checked for its size and
//   for content (not one flat colour).
// Without Vulkan (the thumbnails need it) or without chromium the tests are skipped; under CI=true
// either is a failure.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include <algorithm>
#include <cctype>
#include <nlohmann/json.hpp>

#include "../cli/run_chainshift.h"
#include "../test_files.h"
#include "chainshift/render.h"

namespace chainshift {
namespace {

namespace fs = std::filesystem;
using testing::read_all;
using testing::RunResult;
using testing::TempDir;

std::string data(const std::string& name) { return std::string(CHAINSHIFT_TEST_DATA_DIR) + "/" + name; }

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

// The smallest bundled pair that bake tests use: CesiumMan's 48-frame walk (BVH) onto CesiumMan
// and onto the KayKit mannequin, two jobs, on the CPU.
std::vector<std::string> bake_args(const TempDir& dir, const std::vector<std::string>& sources) {
  std::vector<std::string> args = {"bake", "--source"};
  args.insert(args.end(), sources.begin(), sources.end());
  for (const std::string& a : {std::string("--target"), data("cesiumman/CesiumMan.gltf"), data("kaykit_mannequin/manny_med_mod.gltf"),
                               std::string("--out"), dir.file("out"), std::string("--report"), dir.file("report"),
                               std::string("--device"), std::string("cpu"), std::string("--jobs"), std::string("2")})
    args.push_back(a);
  return args;
}

// The report needs the renderer's Vulkan device: skip without one (a failure under CI=true).
#define SKIP_WITHOUT_VULKAN(result)                                                                                 \
  do {                                                                                                              \
    if ((result).err.find("needs a Vulkan device") != std::string::npos) {                                          \
      if (in_ci()) FAIL() << "CI=true and no Vulkan device for the report's thumbnails:\n" << (result).describe();  \
      GTEST_SKIP() << "no Vulkan device for the report's thumbnails (CI=true makes this a failure)";                \
    }                                                                                                               \
  } while (0)

size_t count(const std::string& text, const std::string& what) {
  size_t n = 0;
  for (size_t at = text.find(what); at != std::string::npos; at = text.find(what, at + what.size())) ++n;
  return n;
}

// Scanned by hand: std::regex trips GCC 12's -Wmaybe-uninitialized under the sanitizers.
std::vector<std::string> image_sources(const std::string& html) {
  std::vector<std::string> out;
  for (size_t at = html.find("<img"); at != std::string::npos; at = html.find("<img", at + 4)) {
    const size_t end = html.find('>', at);
    const std::string tag = html.substr(at, end == std::string::npos ? std::string::npos : end - at);
    const size_t src = tag.find(" src=\"");
    if (src == std::string::npos) continue;
    const size_t close = tag.find('"', src + 6);
    if (close != std::string::npos) out.push_back(tag.substr(src + 6, close - src - 6));
  }
  return out;
}

// Letters, digits and -._ only, and not empty.
bool plain_file_name(const std::string& name) {
  return !name.empty() && std::all_of(name.begin(), name.end(), [](char c) {
    return std::isalnum(static_cast<unsigned char>(c)) || c == '.' || c == '_' || c == '-';
  });
}

std::string html_escape(const std::string& text) {
  std::string out;
  for (char c : text) out += c == '&' ? "&amp;" : c == '<' ? "&lt;" : c == '>' ? "&gt;" : c == '"' ? "&quot;" : c == '\'' ? "&#39;" : std::string(1, c);
  return out;
}

// The target and source chain names `retarget --json` gives for this pair.
std::set<std::string> chain_names(const TempDir& dir, const std::string& source, const std::string& target) {
  const RunResult r = testing::run_chainshift({"retarget", source, target, "-o", dir.file("probe.glb"), "--json", "--device", "cpu"});
  EXPECT_TRUE(r.succeeded()) << r.describe();
  std::set<std::string> names;
  if (!r.succeeded()) return names;
  const nlohmann::json report = nlohmann::json::parse(r.out);  // kept: a range-for over a temporary's member dangles
  for (const auto& row : report["mapping"]) {
    names.insert(row["target_chain"].get<std::string>());
    if (row["source_chain"].is_string()) names.insert(row["source_chain"].get<std::string>());
  }
  return names;
}

TEST(BakeReport, OneRowPerJobWithItsChainsAndThumbnails) {
  TempDir dir;
  const RunResult r = testing::run_chainshift(bake_args(dir, {data("cesiumman_walk.bvh")}));
  SKIP_WITHOUT_VULKAN(r);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const fs::path page = dir.path / "report" / "index.html";
  ASSERT_TRUE(fs::exists(page)) << r.describe();
  EXPECT_NE(r.out.find("report: " + page.string()), std::string::npos) << r.out;
  const std::string html = read_all(page);
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0u);
  EXPECT_EQ(html.find("<script"), std::string::npos) << "the page has no script";
  EXPECT_EQ(count(html, "<section class=\"job"), 2u);
  EXPECT_NE(html.find("id=\"job-0\""), std::string::npos);
  EXPECT_NE(html.find("id=\"job-1\""), std::string::npos);
  EXPECT_EQ(count(html, "<table class=\"mapping\">"), 2u);
  EXPECT_EQ(count(html, "<svg class=\"chart\""), 2u) << "a chart per job";
  EXPECT_NE(html.find("bone-length drift"), std::string::npos);
  EXPECT_NE(html.find("contact frames"), std::string::npos);
  for (const std::string& target : {data("cesiumman/CesiumMan.gltf"), data("kaykit_mannequin/manny_med_mod.gltf")})
    for (const std::string& name : chain_names(dir, data("cesiumman_walk.bvh"), target))
      EXPECT_NE(html.find(">" + html_escape(name) + "<"), std::string::npos) << "chain " << name << " not named on the page";

  // Every image is a PNG in DIR, of the size the page gives it; no temporary file is left.
  const std::vector<std::string> images = image_sources(html);
  EXPECT_EQ(images.size(), 2u) << "a thumbnail sheet per job";
  for (const std::string& src : images) {
    EXPECT_EQ(src.find('/'), std::string::npos) << src << ": an image outside DIR";
    const fs::path file = dir.path / "report" / src;
    ASSERT_TRUE(fs::exists(file)) << src;
    const render::Image png = render::read_png(file.string()).take();
    EXPECT_NE(html.find("src=\"" + src + "\" width=\"" + std::to_string(png.width) + "\" height=\"" + std::to_string(png.height) + "\""),
              std::string::npos)
        << src;
    EXPECT_GE(png.height, 128);
    EXPECT_LE(png.height, 320);
  }
  for (const auto& e : fs::directory_iterator(dir.path / "report"))
    EXPECT_NE(e.path().filename().string()[0], '.') << "left behind: " << e.path();
}

TEST(BakeReport, NamesAreEscapedAndFileNamesSanitised) {
  TempDir dir;
  const std::string odd = "walk <b>&\"it's\"";
  fs::copy_file(data("cesiumman_walk.bvh"), dir.path / (odd + ".bvh"));
  std::vector<std::string> args = bake_args(dir, {(dir.path / (odd + ".bvh")).string()});
  const RunResult r = testing::run_chainshift(args);
  SKIP_WITHOUT_VULKAN(r);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const std::string html = read_all(dir.path / "report" / "index.html");
  EXPECT_NE(html.find(html_escape(odd + ".bvh")), std::string::npos);
  EXPECT_EQ(html.find("<b>"), std::string::npos) << "a name went onto the page unescaped";
  for (const auto& e : fs::directory_iterator(dir.path / "report")) {
    const std::string name = e.path().filename().string();
    EXPECT_TRUE(plain_file_name(name)) << name;
  }
}

TEST(BakeReport, ErrorsBeforeAnyJob) {
  TempDir dir;
  testing::write_all(dir.path / "report", "a file, not a folder");
  const RunResult r = testing::run_chainshift(bake_args(dir, {data("cesiumman_walk.bvh")}));
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("--report"), std::string::npos) << r.describe();
  EXPECT_FALSE(fs::exists(dir.path / "out" / "cesiumman_walk__CesiumMan.glb")) << "a job ran";
}

// No Vulkan driver (the loader pointed at none): a clear error before any job runs, no report
// folder made.
TEST(BakeReport, WithoutVulkanIsAClearErrorBeforeAnyJob) {
  TempDir dir;
  ::setenv("VK_ICD_FILENAMES", "/nonexistent/icd.json", 1);
  ::setenv("VK_DRIVER_FILES", "/nonexistent/icd.json", 1);
  const RunResult r = testing::run_chainshift(bake_args(dir, {data("cesiumman_walk.bvh")}));
  ::unsetenv("VK_ICD_FILENAMES");
  ::unsetenv("VK_DRIVER_FILES");
  EXPECT_TRUE(r.failed_cleanly()) << r.describe();
  EXPECT_NE(r.err.find("--report: the thumbnails are drawn by the preview renderer, which needs a Vulkan device"), std::string::npos)
      << r.describe();
  EXPECT_FALSE(fs::exists(dir.path / "report"));
  EXPECT_FALSE(fs::exists(dir.path / "out" / "cesiumman_walk__CesiumMan.glb")) << "a job ran";
}

// SIGINT after the first finished job: the page lists the finished jobs with their thumbnails and
// the others as not run.
TEST(BakeReport, InterruptedBakeWritesTheFinishedJobs) {
  TempDir dir;
  constexpr int kJobs = 8;
  fs::create_directories(dir.path / "sources");
  for (int k = 0; k < kJobs; ++k) fs::copy_file(data("cmu_01_01.bvh"), dir.path / "sources" / ("take" + std::to_string(k) + ".bvh"));
  const testing::Spawned bake = testing::spawn_chainshift({"bake", "--source", (dir.path / "sources").string(), "--target",
                                                          data("cesiumman/CesiumMan.gltf"), "--out", dir.file("out"), "--report",
                                                          dir.file("report"), "--jobs", "1", "--device", "cpu"});
  ASSERT_GT(bake.pid, 0) << bake.error;
  const auto start = std::chrono::steady_clock::now();
  auto finished = [&] {
    std::error_code ec;
    for (const auto& e : fs::directory_iterator(dir.path / "out", ec))
      if (e.path().filename().string()[0] != '.') return true;
    return false;
  };
  while (!finished() && std::chrono::steady_clock::now() - start < std::chrono::seconds(60))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  ASSERT_EQ(::kill(bake.pid, SIGINT), 0);
  const RunResult r = testing::wait_chainshift(bake);
  SKIP_WITHOUT_VULKAN(r);
  ASSERT_TRUE(r.exited) << r.describe();
  EXPECT_EQ(r.code, 128 + SIGINT) << r.describe();
  const fs::path page = dir.path / "report" / "index.html";
  ASSERT_TRUE(fs::exists(page)) << r.describe();
  const std::string html = read_all(page);
  EXPECT_EQ(count(html, "<section class=\"job"), static_cast<size_t>(kJobs));
  const size_t ok = count(html, "<span class=\"status ok\">"), not_run = count(html, "<span class=\"status notrun\">");
  EXPECT_GE(ok, 1u);
  EXPECT_GE(not_run, 1u) << "the signal came after the last job";
  EXPECT_EQ(ok + not_run, static_cast<size_t>(kJobs));
  EXPECT_NE(html.find("interrupted by SIGINT"), std::string::npos);
  for (const std::string& src : image_sources(html)) EXPECT_TRUE(fs::exists(dir.path / "report" / src)) << src;
  EXPECT_EQ(image_sources(html).size(), ok);
}

// ---- Headless Chromium ----

std::string chromium_path() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"})
    if (fs::exists(p)) return p;
  return "";
}

std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

// Runs chromium headless with `flags` on `url`; stdout into *out, stderr into *err. The exit status.
int run_chromium(const TempDir& dir, const std::string& flags, const std::string& url, std::string* out, std::string* err) {
  const std::string cmd = "timeout 60 " + quote(chromium_path()) + " --headless --no-sandbox --disable-gpu --no-first-run " +
                          "--disable-extensions --disable-background-networking --user-data-dir=" + quote(dir.file("profile")) +
                          " " + flags + " " + quote(url) + " >" + quote(dir.file("chromium.out")) + " 2>" +
                          quote(dir.file("chromium.err"));
  const int status = std::system(cmd.c_str());
  *out = read_all(dir.file("chromium.out"));
  *err = read_all(dir.file("chromium.err"));
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(BakeReportChromium, LoadsWithoutErrorsEveryImageLoadsAndAScreenshotIsTaken) {
  if (chromium_path().empty()) {
    if (in_ci()) FAIL() << "CI=true and chromium is not installed (scripts/setup.sh installs it)";
    GTEST_SKIP() << "chromium not installed (CI=true makes this a failure)";
  }
  TempDir dir;
  const RunResult r = testing::run_chainshift(bake_args(dir, {data("cesiumman_walk.bvh")}));
  SKIP_WITHOUT_VULKAN(r);
  ASSERT_TRUE(r.succeeded()) << r.describe();
  const fs::path page = dir.path / "report" / "index.html";
  const std::string url = "file://" + page.string();
  const size_t images = image_sources(read_all(page)).size();
  ASSERT_EQ(images, 2u);

  // 1. The page with console logging on, and a screenshot.
  const std::string shot = dir.file("report.png");
  std::string out, err;
  const int rc = run_chromium(dir, "--enable-logging=stderr --v=0 --hide-scrollbars --window-size=1280,1400 --virtual-time-budget=5000 --screenshot=" + quote(shot),
                              url, &out, &err);
  ASSERT_EQ(rc, 0) << err;
  for (const std::string& line : testing::lines_of(err)) {
    // Every console message is logged as "...:CONSOLE:<line>] ..." (an uncaught exception, a
    // console.error, a resource that failed to load); the page has no script, so any is an error.
    const bool console = line.find(":CONSOLE") != std::string::npos || line.find("Uncaught") != std::string::npos ||
                         line.find("Failed to load resource") != std::string::npos;
    EXPECT_FALSE(console) << "chromium: " << line;
  }
  ASSERT_TRUE(fs::exists(shot)) << err;
  const render::Image screenshot = render::read_png(shot).take();
  EXPECT_EQ(screenshot.width, 1280);
  EXPECT_EQ(screenshot.height, 1400);
  std::set<std::uint32_t> colors;
  for (int y = 0; y < screenshot.height; y += 7)
    for (int x = 0; x < screenshot.width; x += 7) {
      const glm::u8vec4 p = screenshot.at(x, y);
      colors.insert(p.r | (p.g << 8) | (p.b << 16));
    }
  EXPECT_GT(colors.size(), 50u) << "the screenshot is nearly one colour";
  // Kept beside the build for a look (CHAINSHIFT_REPORT_SCREENSHOT names where).
  if (const char* keep = std::getenv("CHAINSHIFT_REPORT_SCREENSHOT")) fs::copy_file(shot, keep, fs::copy_options::overwrite_existing);

  // 2. Every image of the page loaded: a test page loads the report in an iframe and writes what
  // it finds into its own DOM.
  const std::string check = dir.file("check.html");
  testing::write_all(check, "<!DOCTYPE html><html><body><pre id=\"result\">pending</pre>"
                            "<iframe id=\"report\" src=\"report/index.html\" width=\"1280\" height=\"800\"></iframe><script>"
                            "document.getElementById('report').addEventListener('load', function () {"
                            "  var out = [];"
                            "  try {"
                            "    var images = this.contentDocument.images;"
                            "    for (var i = 0; i < images.length; ++i)"
                            "      out.push((images[i].complete && images[i].naturalWidth > 0 ? 'loaded ' : 'broken ') +"
                            "               images[i].naturalWidth + 'x' + images[i].naturalHeight + ' ' + images[i].getAttribute('src'));"
                            "  } catch (e) { out.push('error ' + e); }"
                            "  document.getElementById('result').textContent = 'images ' + out.length + '\\n' + out.join('\\n');"
                            "});</script></body></html>\n");
  ASSERT_EQ(run_chromium(dir, "--allow-file-access-from-files --virtual-time-budget=5000 --dump-dom", "file://" + check, &out, &err), 0)
      << err;
  const size_t at = out.find("<pre id=\"result\">");
  ASSERT_NE(at, std::string::npos) << out;
  const std::string result = out.substr(at, out.find("</pre>", at) - at);
  std::printf("[chromium] %s\n", result.c_str());
  EXPECT_NE(result.find("images " + std::to_string(images)), std::string::npos) << result;
  EXPECT_EQ(count(result, "\nloaded "), images) << result;
  EXPECT_EQ(result.find("broken"), std::string::npos) << result;
  EXPECT_EQ(result.find("error"), std::string::npos) << result;
}

}  // namespace
}  // namespace chainshift
