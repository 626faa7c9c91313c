// chainshift view without a display: the window under Xvfb (xvfb-run) on lavapipe, driven by
// --script files, with the validation layer on (--validation: any message fails the run).
//
// - a scripted run changes settings, draws frames, takes screenshots (the whole window, and the 3D
//   views alone, which are compared with tests/data/view/*.png: kTolerance per channel on all but
//   kAllowedFraction of the pixels, as tests/render does) and saves the mapping and the settings;
// - what the window retargets, after edits of the mapping and the settings, baked from the window,
//   is byte for byte what `chainshift retarget --device cpu` writes with the saved files;
//   every clip baked from the window likewise matches `retarget --all-clips`;
// - bad scripts fail before a window opens, naming the line.
//
// CHAINSHIFT_UPDATE_VIEW_REFERENCES=1 writes the reference images again (look at them before
// committing). Without xvfb-run the tests skip; under CI=true that is a failure.
#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "../test_files.h"
#include "../test_util.h"
#include "chainshift/io.h"
#include "chainshift/render.h"

namespace chainshift {
namespace {

using testing::data_path;
using testing::TempDir;

constexpr int kTolerance = 24;              // per channel, out of 255
constexpr double kAllowedFraction = 0.005;  // of the pixels may differ by more

bool in_ci() {
  const char* ci = std::getenv("CI");
  return ci && std::string(ci) == "true";
}

std::string quote(const std::string& text) {
  std::string out = "'";
  for (char c : text) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct ProcessRun {
  int code = -1;
  std::string out, err;
  std::string describe() const { return "exit code " + std::to_string(code) + "\n--- stdout ---\n" + out + "\n--- stderr ---\n" + err; }
};

// Runs `chainshift ARGS` (under xvfb-run when `display`), stdout and stderr kept.
ProcessRun run(const TempDir& dir, const std::vector<std::string>& args, bool display) {
  std::string command;
  if (display) command = quote(CHAINSHIFT_XVFB_RUN) + " -a -s '-screen 0 1280x720x24' ";
  command += quote(CHAINSHIFT_EXE);
  for (const std::string& a : args) command += " " + quote(a);
  const std::string out = dir.file("run.out"), err = dir.file("run.err");
  command += " >" + quote(out) + " 2>" + quote(err);
  const int status = std::system(command.c_str());
  ProcessRun r;
  r.code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  return r;
}

std::string write_text(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.file(name);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  return path;
}

const std::string kSource = "cesiumman/CesiumMan.gltf";
const std::string kTarget = "rigify_human.glb";

class View : public ::testing::Test {
 protected:
  void SetUp() override {
    if (std::string(CHAINSHIFT_XVFB_RUN).empty()) {
      if (in_ci()) FAIL() << "CI=true and xvfb-run is not installed (package xvfb)";
      GTEST_SKIP() << "xvfb-run not installed (package xvfb): view test skipped (CI=true makes this a failure)";
    }
  }

  // `chainshift view SOURCE TARGET --size 640x360 --validation --script` with `script`; checks that
  // it ran cleanly with the validation layer silent.
  void run_script(const std::string& script, std::vector<std::string> extra = {}, const std::string& source = data_path(kSource)) {
    const std::string file = write_text(dir_, "script.txt", script);
    std::vector<std::string> args = {"view", source, data_path(kTarget), "--size", "640x360", "--samples", "4", "--validation", "--script", file};
    args.insert(args.end(), extra.begin(), extra.end());
    const ProcessRun r = run(dir_, args, true);
    ASSERT_EQ(r.code, 0) << r.describe();
    EXPECT_EQ(r.err.find("validation:"), std::string::npos) << r.describe();
    EXPECT_EQ(r.err.find("Sanitizer"), std::string::npos) << r.describe();
  }

  // `chainshift retarget ARGS --device cpu` (ARGS ending in -o OUT) writes the bytes of `baked`.
  void expect_retarget_writes(const std::string& baked, std::vector<std::string> args) {
    const std::string out = args.back();
    args.insert(args.begin(), "retarget");
    args.insert(args.end() - 2, {"--device", "cpu"});
    const ProcessRun r = run(dir_, args, false);
    ASSERT_EQ(r.code, 0) << r.describe();
    const std::string a = slurp(baked), b = slurp(out);
    EXPECT_GT(a.size(), 1000u);
    EXPECT_TRUE(a == b) << "the window baked " << a.size() << " bytes, retarget wrote " << b.size();
  }

  TempDir dir_;
};

TEST_F(View, ScriptChangesSettingsTakesScreenshotsAndSavesFiles) {
  const std::string window = dir_.file("window.png"), viewport = dir_.file("viewport.png");
  ASSERT_NO_FATAL_FAILURE(run_script("# tune, look, save\n"
                                     "set /defaults/d 0.5\n"
                                     "set /root_motion/horizontal_scale 0.8\n"
                                     "frame 10\n"
                                     "sticks on\n"
                                     "orbit 30 12\n"
                                     "advance 2\n"
                                     "screenshot " + window + "\n"
                                     "screenshot " + viewport + " viewport\n"
                                     "save-mapping " + dir_.file("m.json") + "\n"
                                     "save-settings " + dir_.file("s.json") + "\n"
                                     "quit\n"));
  const render::Image whole = render::read_png(window).take();
  EXPECT_EQ(whole.width, 640);
  EXPECT_EQ(whole.height, 360);
  const render::Image views = render::read_png(viewport).take();
  EXPECT_EQ(views.height, 360);
  EXPECT_LT(views.width, 640);  // the panel is left out

  const std::string reference = data_path("view/cesiumman_rigify_viewport_640x360.png");
  const char* update = std::getenv("CHAINSHIFT_UPDATE_VIEW_REFERENCES");
  if (update && std::string(update) == "1") {
    std::filesystem::create_directories(std::filesystem::path(reference).parent_path());
    ASSERT_TRUE(render::write_png(reference, views).ok());
    std::printf("wrote %s\n", reference.c_str());
  } else {
    const render::Image expected = render::read_png(reference).take();
    const render::ImageDifference d = render::compare_images(views, expected, kTolerance);
    const std::string kept = (std::filesystem::temp_directory_path() / "chainshift_view_viewport.png").string();
    if (d.fraction_over > kAllowedFraction) (void)render::write_png(kept, views);
    EXPECT_LE(d.fraction_over, kAllowedFraction) << "largest difference " << d.max_difference << "; what was drawn: " << kept;
  }

  // The saved settings hold the changes; the mapping reads back onto the rigs.
  const RetargetSettings s = io::read_settings(dir_.file("s.json")).take();
  EXPECT_EQ(s.defaults.d, 0.5f);
  EXPECT_EQ(s.root.horizontal_scale, 0.8f);
  const auto mapping = nlohmann::json::parse(slurp(dir_.file("m.json")));
  EXPECT_EQ(mapping["source"], data_path(kSource));
  EXPECT_FALSE(mapping["pairs"].empty());
}

// The window resized (as a drag of its border does): the swapchain is made again, the views are laid
// out from the new size (the panel 30 % of the width, 260 to 420 pixels, the views share the rest),
// and the frames drawn after it are that size, with the validation layer silent.
TEST_F(View, ResizedWindowDrawsAtTheNewSize) {
  const std::string large = dir_.file("large.png"), views = dir_.file("views.png"), small = dir_.file("small.png");
  ASSERT_NO_FATAL_FAILURE(run_script("advance 1\n"
                                     "resize 800 450\n"
                                     "advance 2\n"
                                     "screenshot " + large + "\n"
                                     "screenshot " + views + " viewport\n"
                                     "resize 480 300\n"
                                     "advance 1\n"
                                     "screenshot " + small + "\n"
                                     "quit\n"));
  const render::Image a = render::read_png(large).take();
  EXPECT_EQ(a.width, 800);
  EXPECT_EQ(a.height, 450);
  const render::Image v = render::read_png(views).take();
  EXPECT_EQ(v.width, 540);  // two views of (800 - 260) / 2
  EXPECT_EQ(v.height, 450);
  const render::Image b = render::read_png(small).take();
  EXPECT_EQ(b.width, 480);
  EXPECT_EQ(b.height, 300);
  // Each view is drawn at its new place: the renderer's background in the top right corner of
  // both, the panel's grey right of them.
  const glm::u8vec4 background = a.at(267, 2);
  EXPECT_EQ(a.at(537, 2), background);
  EXPECT_EQ(b.at(107, 2), background);
  EXPECT_EQ(b.at(217, 2), background);
  EXPECT_EQ(background, glm::u8vec4(247, 248, 250, 255));
  EXPECT_NE(a.at(545, 445), background);
  EXPECT_NE(b.at(225, 295), background);
}

// A paused frame whose views show what they showed is not rendered again (the pictures are copied
// as they are), and looks the same; a playing frame is rendered, and so is a paused one whose
// camera changed.
TEST_F(View, UnchangedPausedViewsAreNotRenderedAgain) {
  const std::string first = dir_.file("first.png"), again = dir_.file("again.png");
  ASSERT_NO_FATAL_FAILURE(run_script("frame 10\n"
                                     "advance 1\n"
                                     "screenshot " + first + " viewport\n"
                                     "bench 4\n"
                                     "screenshot " + again + " viewport\n"
                                     "orbit 50 10\n"
                                     "bench 1\n"
                                     "play\n"
                                     "bench 3\n"
                                     "quit\n"));
  const std::string printed = slurp(dir_.file("run.out"));
  EXPECT_NE(printed.find("(both views rendered in 0 of the 4 frames)"), std::string::npos) << printed;
  EXPECT_NE(printed.find("(both views rendered in 1 of the 1 frames)"), std::string::npos) << printed;
  EXPECT_NE(printed.find("(both views rendered in 3 of the 3 frames)"), std::string::npos) << printed;
  const render::Image a = render::read_png(first).take();
  const render::Image b = render::read_png(again).take();
  EXPECT_GT(a.width, 100);
  EXPECT_TRUE(a.pixels == b.pixels);
}

// The window's retarget after edits of the mapping, the weights and per-chain settings, baked from
// the window, is what `retarget` writes with the files the window saved: the same bytes.
TEST_F(View, BakeIsByteForByteWhatRetargetWritesWithTheSavedFiles) {
  const std::string m = dir_.file("m.json"), s = dir_.file("s.json");
  for (const std::string ext : {".glb", ".bvh"}) {
    SCOPED_TRACE(ext);
    const std::string baked = dir_.file("baked" + ext), cli = dir_.file("cli" + ext);
    ASSERT_NO_FATAL_FAILURE(run_script("weights length=0.6\n"
                                       "pair shoulder.L -\n"
                                       "set /chains/thigh.L/solver \"ccd\"\n"
                                       "set /chains/thigh.R/ik \"off\"\n"
                                       "set /defaults/iterations 9\n"
                                       "set /root_motion/vertical_scale 0.9\n"
                                       "set /defaults/plant false\n"
                                       "play\n"
                                       "advance 3\n"
                                       "save-mapping " + m + "\n"
                                       "save-settings " + s + "\n"
                                       "bake " + baked + "\n"
                                       "quit\n"));
    ASSERT_NO_FATAL_FAILURE(expect_retarget_writes(baked, {data_path(kSource), data_path(kTarget), "--mapping", m, "--settings", s, "-o", cli}));
    // The edits are in the files.
    const RetargetSettings read = io::read_settings(s).take();
    EXPECT_EQ(read.chains.at("thigh.L").solver, Solver::kCcd);
    EXPECT_EQ(read.chains.at("thigh.R").ik, IkMode::kOff);
    EXPECT_EQ(read.defaults.iterations, 9);
    const nlohmann::json saved = nlohmann::json::parse(slurp(m));  // kept: a range-for over a temporary's member dangles
    for (const auto& pair : saved["pairs"])
      if (pair["target_chain"] == "shoulder.L") {
        EXPECT_TRUE(pair["source_chain"].is_null());
      }
  }
}

// The mapping table's drag-and-drop (the script's drop and drop-row) saves the mapping file the
// pick-list's edits (pair) save, byte for byte.
TEST_F(View, DragAndDropSavesTheMappingThePickListSaves) {
  const std::string picked = dir_.file("picked.json"), dropped = dir_.file("dropped.json");
  ASSERT_NO_FATAL_FAILURE(run_script("pair shoulder.L Skeleton_arm_joint_R\n"
                                     "pair palm.01.L Skeleton_arm_joint_L__4_\n"
                                     "pair thigh.L -\n"
                                     "pair spine -\n"
                                     "pair toe.R leg_joint_R_1\n"
                                     "advance 1\n"
                                     "save-mapping " + picked + "\n"));
  ASSERT_NO_FATAL_FAILURE(run_script("drop Skeleton_arm_joint_R shoulder.L\n"
                                     "drop Skeleton_arm_joint_L__4_ palm.01.L\n"
                                     "drop - thigh.L\n"
                                     "drop-row spine unpaired\n"
                                     "drop-row thigh.R toe.R\n"
                                     "advance 1\n"
                                     "save-mapping " + dropped + "\n"));
  const std::string a = slurp(picked), b = slurp(dropped);
  EXPECT_GT(a.size(), 100u);
  EXPECT_EQ(a, b);
  const nlohmann::json saved = nlohmann::json::parse(b);
  int cleared = 0;
  for (const auto& pair : saved["pairs"])
    if (pair["target_chain"] == "thigh.L" || pair["target_chain"] == "spine") cleared += pair["source_chain"].is_null() ? 1 : 0;
  EXPECT_EQ(cleared, 2);
}

// Every clip baked from the window (bake-all: RobotExpressive's 14) is what `retarget --all-clips`
// writes with the saved files.
TEST_F(View, BakeAllIsWhatRetargetAllClipsWrites) {
  const std::string m = dir_.file("m.json"), s = dir_.file("s.json"), baked = dir_.file("all.glb"), cli = dir_.file("cli.glb");
  const std::string source = data_path("RobotExpressive.glb");
  ASSERT_NO_FATAL_FAILURE(run_script("set /defaults/d 0.7\n"
                                     "set /root_motion/in_place true\n"
                                     "save-mapping " + m + "\n"
                                     "save-settings " + s + "\n"
                                     "bake-all " + baked + "\n",
                                     {}, source));
  ASSERT_NO_FATAL_FAILURE(
      expect_retarget_writes(baked, {source, data_path(kTarget), "--all-clips", "--mapping", m, "--settings", s, "-o", cli}));
  const Character all = io::load_character(baked).take();
  EXPECT_GT(all.clips.size(), 10u);
}

TEST(ViewScript, BadScriptsFailBeforeAWindowOpensNamingTheLine) {
  TempDir dir;
  struct Case {
    std::string script, message;
  };
  const std::vector<Case> cases = {{"advance 2\nfly away\n", ":2: unknown action 'fly'"},
                                   {"frame ten\n", ":1: frame: 'ten' is not a whole number"},
                                   {"set /defaults/d\n", ":1: set: needs a JSON pointer and a value"},
                                   {"sticks maybe\n", ":1: sticks: takes on or off"},
                                   {"drop-row\n", ":1: drop-row: takes 2 argument(s)"},
                                   {"advance 1\nresize 800 10\n", ":2: resize: takes a width and a height, 32 to 2048 pixels each"}};
  for (const Case& c : cases) {
    const std::string file = write_text(dir, "bad.txt", c.script);
    const ProcessRun r = run(dir, {"view", data_path(kSource), data_path(kTarget), "--script", file}, false);
    EXPECT_EQ(r.code, 1) << r.describe();
    EXPECT_NE(r.err.find(file + c.message), std::string::npos) << r.describe();
  }
}

}  // namespace
}  // namespace chainshift
