// Retarget settings files: every key, per-chain resolution onto the defaults, and bad input that
// must name the file and the key path.
#include <gtest/gtest.h>

#include <fstream>
#include <string>

#include "../test_util.h"
#include "chainshift/io.h"

namespace chainshift::io {
namespace {

using chainshift::testing::TempDir;

std::string write_settings(const TempDir& dir, const std::string& name, const std::string& text) {
  const std::string path = dir.file(name);
  std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
  return path;
}

// The message of a settings file that must fail.
std::string failure(const TempDir& dir, const std::string& text) {
  const std::string path = write_settings(dir, "s.json", text);
  const Result<RetargetSettings> r = read_settings(path);
  EXPECT_FALSE(r.ok()) << text;
  if (r.ok()) return "";
  const std::string message = r.error().what();
  EXPECT_EQ(message.rfind(path + ": ", 0), 0u) << "does not start with the file name: " << message;
  return message;
}

TEST(Settings, EmptyObjectGivesTheBuiltInDefaults) {
  TempDir dir;
  const RetargetSettings s = read_settings(write_settings(dir, "s.json", "{}")).take();
  const RetargetSettings d;
  EXPECT_EQ(s.defaults.ik, d.defaults.ik);
  EXPECT_EQ(s.defaults.solver, d.defaults.solver);
  EXPECT_EQ(s.defaults.iterations, d.defaults.iterations);
  EXPECT_FLOAT_EQ(s.defaults.tolerance, d.defaults.tolerance);
  EXPECT_FLOAT_EQ(s.defaults.d, d.defaults.d);
  EXPECT_EQ(s.defaults.anchor, d.defaults.anchor);
  EXPECT_TRUE(s.chains.empty());
  EXPECT_EQ(s.root.floor, FloorMode::kAuto);
  EXPECT_FLOAT_EQ(s.root.horizontal_scale, 1.0f);
  EXPECT_FLOAT_EQ(s.root.vertical_scale, 1.0f);
  EXPECT_FALSE(s.root.in_place);
  EXPECT_EQ(s.alignment, RestAlignment::kAlign);
  EXPECT_FLOAT_EQ(s.fps, 0.0f);
}

TEST(Settings, ReadsEveryKey) {
  TempDir dir;
  const RetargetSettings s = read_settings(write_settings(dir, "s.json", R"({
    "defaults": {"ik": "on", "solver": "ccd", "iterations": 40, "tolerance": 0.001, "d": 0.5, "anchor": "world"},
    "root_motion": {"floor": "clip", "horizontal_scale": 0.5, "vertical_scale": 2, "in_place": true},
    "rest_alignment": "none",
    "fps": 30
  })")).take();
  EXPECT_EQ(s.defaults.ik, IkMode::kOn);
  EXPECT_EQ(s.defaults.solver, Solver::kCcd);
  EXPECT_EQ(s.defaults.iterations, 40);
  EXPECT_FLOAT_EQ(s.defaults.tolerance, 0.001f);
  EXPECT_FLOAT_EQ(s.defaults.d, 0.5f);
  EXPECT_EQ(s.defaults.anchor, Anchor::kWorld);
  EXPECT_EQ(s.root.floor, FloorMode::kClip);
  EXPECT_FLOAT_EQ(s.root.horizontal_scale, 0.5f);
  EXPECT_FLOAT_EQ(s.root.vertical_scale, 2.0f);
  EXPECT_TRUE(s.root.in_place);
  EXPECT_EQ(s.alignment, RestAlignment::kNone);
  EXPECT_FLOAT_EQ(s.fps, 30.0f);
}

TEST(Settings, EveryEnumValueIsAccepted) {
  TempDir dir;
  const std::pair<const char*, Solver> solvers[] = {{"fabrik", Solver::kFabrik}, {"ccd", Solver::kCcd}, {"jacobian", Solver::kJacobian}};
  for (const auto& [name, solver] : solvers) {
    const auto s = read_settings(write_settings(dir, "s.json", std::string(R"({"defaults":{"solver":")") + name + "\"}}")).take();
    EXPECT_EQ(s.defaults.solver, solver) << name;
  }
  const std::pair<const char*, IkMode> modes[] = {{"auto", IkMode::kAuto}, {"on", IkMode::kOn}, {"off", IkMode::kOff}};
  for (const auto& [name, mode] : modes) {
    const auto s = read_settings(write_settings(dir, "s.json", std::string(R"({"defaults":{"ik":")") + name + "\"}}")).take();
    EXPECT_EQ(s.defaults.ik, mode) << name;
  }
  const std::pair<const char*, Anchor> anchors[] = {
      {"auto", Anchor::kAuto}, {"relative", Anchor::kRelative}, {"world", Anchor::kWorld}, {"floor", Anchor::kFloor}};
  for (const auto& [name, anchor] : anchors) {
    const auto s = read_settings(write_settings(dir, "s.json", std::string(R"({"defaults":{"anchor":")") + name + "\"}}")).take();
    EXPECT_EQ(s.defaults.anchor, anchor) << name;
  }
  const std::pair<const char*, FloorMode> floors[] = {{"auto", FloorMode::kAuto}, {"world", FloorMode::kWorld}, {"clip", FloorMode::kClip}};
  for (const auto& [name, floor] : floors) {
    const auto s = read_settings(write_settings(dir, "s.json", std::string(R"({"root_motion":{"floor":")") + name + "\"}}")).take();
    EXPECT_EQ(s.root.floor, floor) << name;
  }
}

TEST(Settings, ChainOverridesResolveOntoTheDefaults) {
  TempDir dir;
  const RetargetSettings s = read_settings(write_settings(dir, "s.json", R"({
    "chains": {"upperarm.l": {"solver": "jacobian"}, "thigh.r": {"ik": "off", "d": 0}},
    "defaults": {"ik": "on", "iterations": 8, "d": 0.25}
  })")).take();
  ASSERT_EQ(s.chains.size(), 2u);
  const ChainSettings& arm = s.for_chain("upperarm.l");
  EXPECT_EQ(arm.solver, Solver::kJacobian);
  EXPECT_EQ(arm.ik, IkMode::kOn);  // from the defaults, although "chains" comes first in the file
  EXPECT_EQ(arm.iterations, 8);
  EXPECT_FLOAT_EQ(arm.d, 0.25f);
  const ChainSettings& thigh = s.for_chain("thigh.r");
  EXPECT_EQ(thigh.ik, IkMode::kOff);
  EXPECT_FLOAT_EQ(thigh.d, 0.0f);
  EXPECT_EQ(thigh.iterations, 8);
  EXPECT_EQ(thigh.solver, Solver::kFabrik);
  // A chain the file does not name takes the defaults.
  EXPECT_EQ(s.for_chain("spine").ik, IkMode::kOn);
  EXPECT_EQ(s.for_chain("spine").iterations, 8);
}

TEST(Settings, OrderOfDefaultsAndChainsDoesNotMatter) {
  TempDir dir;
  const auto a = read_settings(write_settings(dir, "a.json", R"({"defaults":{"d":0.5,"ik":"on"},"chains":{"x":{"solver":"ccd"}}})")).take();
  const auto b = read_settings(write_settings(dir, "b.json", R"({"chains":{"x":{"solver":"ccd"}},"defaults":{"ik":"on","d":0.5}})")).take();
  EXPECT_EQ(a.for_chain("x").solver, b.for_chain("x").solver);
  EXPECT_EQ(a.for_chain("x").ik, b.for_chain("x").ik);
  EXPECT_FLOAT_EQ(a.for_chain("x").d, b.for_chain("x").d);
  EXPECT_EQ(b.for_chain("x").ik, IkMode::kOn);
}

TEST(Settings, UnknownValuesNameTheKeyPath) {
  TempDir dir;
  EXPECT_NE(failure(dir, R"({"chains":{"upperarm.l":{"solver":"foo"}}})").find("chains.upperarm.l.solver: unknown solver 'foo'"),
            std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"ik":"sometimes"}})").find("defaults.ik: unknown ik mode 'sometimes'"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"anchor":"moon"}})").find("defaults.anchor"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"root_motion":{"floor":"ceiling"}})").find("root_motion.floor"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"rest_alignment":"maybe"})").find("rest_alignment"), std::string::npos);
}

TEST(Settings, UnknownKeysAreErrors) {
  TempDir dir;
  EXPECT_NE(failure(dir, R"({"defualts":{}})").find("defualts: unknown key"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"solvr":"ccd"}})").find("defaults.solvr: unknown key"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"chains":{"spine":{"weight":1}}})").find("chains.spine.weight: unknown key"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"root_motion":{"scale":1}})").find("root_motion.scale: unknown key"), std::string::npos);
}

TEST(Settings, WrongTypesAreErrors) {
  TempDir dir;
  EXPECT_NE(failure(dir, R"({"defaults":{"iterations":"many"}})").find("defaults.iterations: must be an integer"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"iterations":2.5}})").find("defaults.iterations"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"d":"one"}})").find("defaults.d: must be a number"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"solver":3}})").find("defaults.solver: must be a string"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"root_motion":{"in_place":1}})").find("root_motion.in_place: must be true or false"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"fps":"30"})").find("fps: must be a number"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":[]})").find("defaults: must be an object"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"chains":[]})").find("chains: must be an object"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"chains":{"spine":true}})").find("chains.spine: must be an object"), std::string::npos);
  EXPECT_NE(failure(dir, R"([1,2])").find("must be a JSON object"), std::string::npos);
}

TEST(Settings, OutOfRangeValuesAreErrors) {
  TempDir dir;
  EXPECT_NE(failure(dir, R"({"defaults":{"iterations":0}})").find("defaults.iterations"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"chains":{"a":{"iterations":-3}}})").find("chains.a.iterations"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"tolerance":0}})").find("defaults.tolerance: must be positive"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"tolerance":-1e-3}})").find("defaults.tolerance"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"fps":-24})").find("fps:"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"root_motion":{"vertical_scale":-1}})").find("root_motion.vertical_scale"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"defaults":{"d":1e300}})").find("defaults.d: must be a finite number"), std::string::npos);
}

// Contacts (issue 12): detection thresholds, and contacts given by hand per source clip in the
// form `retarget --json` lists them (its "slide" is accepted and ignored, so a copied list reads back).
TEST(Settings, ContactsDetectionAndGivenContacts) {
  TempDir dir;
  const RetargetSettings s = read_settings(write_settings(dir, "s.json", R"({
    "contacts": {"detect": {"height": 0.02, "release_height": 0.04, "speed": 0.1, "release_speed": 0.2, "min_duration": 0.25},
                 "clips": {"walk": [{"foot": "LeftFoot", "first": 3, "last": 40, "slide": 0.01},
                                    {"foot": "RightFoot", "first": 30, "last": 70}], "idle": []}}
  })")).take();
  EXPECT_FLOAT_EQ(s.contacts.height, 0.02f);
  EXPECT_FLOAT_EQ(s.contacts.release_height, 0.04f);
  EXPECT_FLOAT_EQ(s.contacts.speed, 0.1f);
  EXPECT_FLOAT_EQ(s.contacts.release_speed, 0.2f);
  EXPECT_FLOAT_EQ(s.contacts.min_duration, 0.25f);
  ASSERT_EQ(s.given_contacts.size(), 2u);
  const auto& walk = s.given_contacts.at("walk");
  ASSERT_EQ(walk.size(), 2u);
  EXPECT_EQ(walk[0].foot, "LeftFoot");
  EXPECT_EQ(walk[0].first, 3);
  EXPECT_EQ(walk[0].last, 40);
  EXPECT_EQ(walk[1].foot, "RightFoot");
  EXPECT_TRUE(s.given_contacts.at("idle").empty());  // an empty list: no contacts at all for that clip
  EXPECT_NE(failure(dir, R"({"contacts":{"detect":{"hieght":0.1}}})").find("contacts.detect.hieght: unknown key"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"contacts":{"detect":{"height":0.1,"release_height":0.05}}})").find("release_height must not be below height"),
            std::string::npos);
  EXPECT_NE(failure(dir, R"({"contacts":{"clips":{"walk":[{"foot":"L","first":9,"last":2}]}}})").find("contacts.clips.walk[0]: last comes before first"),
            std::string::npos);
  EXPECT_NE(failure(dir, R"({"contacts":{"clips":{"walk":[{"foot":"L","first":1}]}}})").find("needs foot, first and last"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"contacts":{"clips":{"walk":[{"foot":"L","first":-1,"last":2}]}}})").find("contacts.clips.walk[0].first"),
            std::string::npos);
  EXPECT_NE(failure(dir, R"({"contacts":{"clips":{"walk":{}}}})").find("contacts.clips.walk: must be an array"), std::string::npos);
  EXPECT_NE(failure(dir, R"({"contacts":{"feet":[]}})").find("contacts.feet: unknown key"), std::string::npos);
}

TEST(Settings, BrokenAndMissingFiles) {
  TempDir dir;
  EXPECT_NE(failure(dir, R"({"defaults":{)").find("not valid JSON"), std::string::npos);
  EXPECT_NE(failure(dir, "").find("not valid JSON"), std::string::npos);
  const std::string missing = dir.file("missing.json");
  const auto r = read_settings(missing);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(std::string(r.error().what()).rfind(missing + ": ", 0), 0u);
}

TEST(Settings, ChainNamesAreCheckedAgainstTheTarget) {
  const Character target = load_character(chainshift::testing::data_path("cesiumman/CesiumMan.gltf")).take();
  const Rig rig = make_rig(target).take();
  ASSERT_FALSE(rig.armature.chains.empty());
  RetargetSettings s;
  s.chains[rig.armature.chains.back().name] = ChainSettings{};
  EXPECT_TRUE(settings_chains_unknown_to(s, rig).empty());
  s.chains["no such chain"] = ChainSettings{};
  const auto unknown = settings_chains_unknown_to(s, rig);
  ASSERT_EQ(unknown.size(), 1u);
  EXPECT_EQ(unknown[0], "no such chain");
}

// settings_to_json writes every field; read back, the settings are the same to the bit (floats in
// their shortest text), and writing them again gives the same text.
TEST(Settings, WriterRoundTripsEveryField) {
  TempDir dir;
  RetargetSettings s;
  s.defaults.ik = IkMode::kOn;
  s.defaults.solver = Solver::kJacobian;
  s.defaults.iterations = 7;
  s.defaults.tolerance = 3.3e-5f;
  s.defaults.d = 0.1f;
  s.defaults.anchor = Anchor::kFloor;
  s.defaults.plant = false;
  s.defaults.blend_frames = 9;
  s.defaults.toe_floor = true;
  ChainSettings leg = s.defaults;
  leg.ik = IkMode::kOff;
  leg.solver = Solver::kCcd;
  leg.d = -0.7f;
  leg.anchor = Anchor::kContact;
  s.chains["leg.L"] = leg;
  s.chains["arm.R"] = ChainSettings{};
  s.root.floor = FloorMode::kClip;
  s.root.horizontal_scale = 0.85f;
  s.root.vertical_scale = 1.0f / 3.0f;
  s.root.in_place = true;
  s.root.foot_contact = false;
  s.root.follow_plants = false;
  s.root.level_hips = false;
  s.alignment = RestAlignment::kNone;
  s.fps = 29.97f;
  s.contacts.height = 0.021f;
  s.contacts.release_height = 0.06f;
  s.contacts.speed = 0.2f;
  s.contacts.release_speed = 0.35f;
  s.contacts.min_duration = 0.05f;
  s.given_contacts["walk"] = {{"LeftFoot", 3, 11}, {"RightToe", 12, 20}};

  const std::string text = settings_to_json(s);
  const std::string path = dir.file("written.json");
  ASSERT_TRUE(write_settings_file(path, s).ok());
  const RetargetSettings r = read_settings(path).take();
  EXPECT_EQ(settings_to_json(r), text);
  auto same_chain = [](const ChainSettings& a, const ChainSettings& b) {
    EXPECT_EQ(a.ik, b.ik);
    EXPECT_EQ(a.solver, b.solver);
    EXPECT_EQ(a.iterations, b.iterations);
    EXPECT_EQ(a.tolerance, b.tolerance);
    EXPECT_EQ(a.d, b.d);
    EXPECT_EQ(a.anchor, b.anchor);
    EXPECT_EQ(a.plant, b.plant);
    EXPECT_EQ(a.blend_frames, b.blend_frames);
    EXPECT_EQ(a.toe_floor, b.toe_floor);
  };
  same_chain(r.defaults, s.defaults);
  ASSERT_EQ(r.chains.size(), 2u);
  same_chain(r.chains.at("leg.L"), leg);
  same_chain(r.chains.at("arm.R"), ChainSettings{});
  EXPECT_EQ(r.root.floor, FloorMode::kClip);
  EXPECT_EQ(r.root.horizontal_scale, s.root.horizontal_scale);
  EXPECT_EQ(r.root.vertical_scale, s.root.vertical_scale);
  EXPECT_TRUE(r.root.in_place);
  EXPECT_FALSE(r.root.foot_contact);
  EXPECT_FALSE(r.root.follow_plants);  // the writer had left it out: a saved file turned it back on
  EXPECT_FALSE(r.root.level_hips);
  EXPECT_EQ(r.alignment, RestAlignment::kNone);
  EXPECT_EQ(r.fps, s.fps);
  EXPECT_EQ(r.contacts.height, s.contacts.height);
  EXPECT_EQ(r.contacts.release_height, s.contacts.release_height);
  EXPECT_EQ(r.contacts.speed, s.contacts.speed);
  EXPECT_EQ(r.contacts.release_speed, s.contacts.release_speed);
  EXPECT_EQ(r.contacts.min_duration, s.contacts.min_duration);
  ASSERT_EQ(r.given_contacts.at("walk").size(), 2u);
  EXPECT_EQ(r.given_contacts.at("walk")[1].foot, "RightToe");
  EXPECT_EQ(r.given_contacts.at("walk")[1].first, 12);
  EXPECT_EQ(r.given_contacts.at("walk")[1].last, 20);
  // The default settings read back as the defaults too.
  EXPECT_EQ(settings_to_json(parse_settings("d.json", settings_to_json(RetargetSettings{})).take()),
            settings_to_json(RetargetSettings{}));
}

}  // namespace
}  // namespace chainshift::io
