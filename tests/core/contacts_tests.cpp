// Foot contacts from the source (issue 12 item 1): a synthetic walk whose contacts are known
// exactly, and the real walks of the bundled data.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <fstream>
#include <map>

#include <nlohmann/json.hpp>

#include "../loaded_rig.h"
#include "../retarget_util.h"
#include "../test_util.h"
#include "chainshift/contacts.h"
#include "chainshift/device.h"

namespace chainshift {
namespace {

// A root and two feet; the feet walk in turn: stance (on the ground, still) for `stance` frames, then
// swing (lifted by 10 % of height in a half sine, moving forward at 2 heights per second).
struct SyntheticWalk {
  Skeleton skeleton;
  DenseClip clip;
  std::vector<std::pair<int, int>> stance[2];  // per foot: exact contact intervals
};

SyntheticWalk synthetic_walk(int frames, int stance, int swing, float fps) {
  SyntheticWalk w;
  Skeleton& s = w.skeleton;
  s.names = {"root", "foot.L", "foot.R"};
  s.parents = {-1, 0, 0};
  s.rest_local.resize(3);
  s.rest_local[1].translation = {0.1f, -1.0f, 0.0f};
  s.rest_local[2].translation = {-0.1f, -1.0f, 0.0f};
  s.rest_local[0].translation = {0.0f, 1.0f, 0.0f};
  s.node_local = s.rest_local;
  s.bind_world.resize(3);
  local_to_world(s, s.rest_local, s.ancestor_world, s.bind_world);
  for (const glm::mat4& b : s.bind_world) s.offset.push_back(glm::inverse(b));
  s.deforms.assign(3, 1);
  s.end_site.assign(3, 0);
  const float height = 1.0f;  // the character's height for the detector
  DenseClip& c = w.clip;
  c.frames = frames;
  c.joints = 3;
  c.ancestor_world.assign(frames, glm::mat4(1.0f));
  c.local.resize(static_cast<size_t>(frames) * 3);
  const int period = stance + swing;
  float x[2] = {0.0f, 0.0f};
  int open[2] = {-1, -1};
  for (int f = 0; f < frames; ++f) {
    c.times.push_back(static_cast<float>(f) / fps);
    c.local[static_cast<size_t>(f) * 3] = s.rest_local[0];
    for (int k = 0; k < 2; ++k) {
      const int phase = (f + k * period / 2) % period;  // the feet half a period apart
      glm::vec3 p = s.rest_local[1 + k].translation;
      if (phase < stance) {
        if (open[k] < 0) open[k] = f;
      } else {
        if (open[k] >= 0) w.stance[k].push_back({open[k], f - 1}), open[k] = -1;
        const float u = static_cast<float>(phase - stance + 1) / static_cast<float>(swing + 1);
        x[k] += 2.0f * height / fps;
        p.y += 0.1f * height * std::sin(3.14159265f * u);
      }
      p.z = x[k];
      c.local[static_cast<size_t>(f) * 3 + 1 + k].translation = p;
    }
  }
  for (int k = 0; k < 2; ++k)
    if (open[k] >= 0) w.stance[k].push_back({open[k], frames - 1});
  return w;
}

TEST(Contacts, SyntheticWalkGivesEveryStancePhaseWithinAFrame) {
  const SyntheticWalk w = synthetic_walk(240, 18, 12, 60.0f);
  const std::vector<FootContact> contacts = detect_contacts(w.skeleton, w.clip, {1, 2}, {0, 1, 0}, 1.0f);
  for (int k = 0; k < 2; ++k) {
    std::vector<FootContact> mine;
    for (const FootContact& c : contacts)
      if (c.joint == 1 + k) mine.push_back(c);
    // Stance phases shorter than the minimum duration (a partial one at the clip's start) are dropped.
    std::vector<std::pair<int, int>> expected;
    for (const auto& [a, b] : w.stance[k])
      if ((b - a) / 60.0f + 1e-6f >= ContactSettings{}.min_duration) expected.push_back({a, b});
    ASSERT_EQ(mine.size(), expected.size()) << w.skeleton.names[1 + k];
    for (size_t i = 0; i < expected.size(); ++i) {
      EXPECT_NEAR(mine[i].first, expected[i].first, 1) << "contact " << i;
      EXPECT_NEAR(mine[i].last, expected[i].second, 1) << "contact " << i;
      EXPECT_EQ(mine[i].name, w.skeleton.names[1 + k]);
    }
  }
}

TEST(Contacts, HysteresisAndMinimumDuration) {
  SyntheticWalk w = synthetic_walk(120, 18, 12, 60.0f);
  ContactSettings strict;
  strict.min_duration = 1.0f;  // longer than any stance phase
  EXPECT_TRUE(detect_contacts(w.skeleton, w.clip, {1, 2}, {0, 1, 0}, 1.0f, strict).empty());
  // A one-frame clip has no speed, and so no contacts.
  w.clip.frames = 1;
  w.clip.times.resize(1);
  w.clip.local.resize(3);
  w.clip.ancestor_world.resize(1);
  EXPECT_TRUE(detect_contacts(w.skeleton, w.clip, {1, 2}, {0, 1, 0}, 1.0f).empty());
}

// The real walks: prepare_clip lists every foot's contacts. KayKit's Walking_A is in place (its
// steps are found against the sliding stance foot); cmu_01_01 walks for 23 s and turns: each ankle
// lands many times, and while in contact it stays within 5 % of height of where it landed (CMU pivots on a foot as it turns).
TEST(Contacts, RealWalksHaveStepsOnEveryFootAndStillFeetWhileInContact) {
  struct Walk {
    const char *source, *reference, *clip, *target;
    int min_steps;
    bool over_ground;  // false: an in-place clip (the stance foot slides back under a still root)
  };
  const Walk walks[] = {{"cmu_01_01.bvh", "", "", "rigify_human.glb", 10, true},
                        {"KayKit_Rig_Medium_MovementBasic.glb", "kaykit_mannequin/manny_med_mod.gltf", "Rig_Medium|Walking_A",
                         "cesiumman/CesiumMan.gltf", 1, false}};
  for (const Walk& walk : walks) {
    SCOPED_TRACE(walk.source);
    const auto s = testing::load(walk.source, walk.reference);
    const auto t = testing::load(walk.target);
    const Clip& clip = s->character.clips[*walk.clip ? s->character.find_clip(walk.clip) : 0];
    const ChainMapping m = match_chains(s->rig, t->rig);
    const ClipWork work = prepare_clip(s->rig, t->rig, m, {}, clip, walk.source, walk.target).take();
    ASSERT_FALSE(work.plan.source_feet.empty());
    const std::vector<glm::mat4> world = world_transforms(s->character.skeleton, work.frames);
    const int nj = work.frames.joints;
    const float h = s->rig.frame.height;
    // Every ankle (the first foot joint of each leg) has its steps.
    std::map<int, int> steps;
    int ankle_contacts = 0;
    for (const FootContact& c : work.contacts) {
      ++steps[c.joint];
      ASSERT_LE(c.first, c.last);
      const glm::vec3 a(world[static_cast<size_t>(c.first) * nj + c.joint][3]);
      // `slide`: the joint's travel along the floor from the first to the last frame, in heights.
      glm::vec3 travel = glm::vec3(world[static_cast<size_t>(c.last) * nj + c.joint][3]) - a;
      travel -= s->rig.frame.up * glm::dot(travel, s->rig.frame.up);
      EXPECT_NEAR(c.slide, glm::length(travel) / h, 1e-5f) << c.name;
      // Planting keeps contacts that slide by up to 0.1 of height: every CMU contact (0.001-0.042),
      // no stance of KayKit's in-place walk (0.19-0.31), whose ankle slides back under a still root.
      if (c.joint == work.plan.source_feet.front() || c.joint == work.plan.source_feet.back()) {
        ++ankle_contacts;
        if (walk.over_ground) EXPECT_LT(c.slide, 0.05f) << c.name << " frames " << c.first << "-" << c.last;
        else EXPECT_GT(c.slide, 0.15f) << c.name << " frames " << c.first << "-" << c.last;
      }
      for (int f = c.first; f <= c.last && walk.over_ground; ++f) {
        glm::vec3 d = glm::vec3(world[static_cast<size_t>(f) * nj + c.joint][3]) - a;
        d -= s->rig.frame.up * glm::dot(d, s->rig.frame.up);
        EXPECT_LE(glm::length(d), 0.05f * h) << c.name << " frames " << c.first << "-" << c.last << " at " << f;
      }
    }
    EXPECT_GE(ankle_contacts, 2 * walk.min_steps);
    int ankles_with_steps = 0;
    for (const auto& [joint, n] : steps) ankles_with_steps += n >= walk.min_steps;
    EXPECT_GE(ankles_with_steps, 2) << "both feet step";
  }
}

}  // namespace
}  // namespace chainshift

namespace chainshift {
namespace {

// Contacts given in the settings file replace detection for their clip: they are planted like
// detected ones, and a foot or frames that do not fit are errors naming the file and the clip.
TEST(Contacts, GivenContactsReplaceDetectionAndArePlanted) {
  const auto s = testing::load("cmu_01_01.bvh");
  const auto t = testing::load("rigify_human.glb");
  const ChainMapping m = match_chains(s->rig, t->rig);
  const Clip& clip = s->character.clips[0];
  const ClipWork detected = prepare_clip(s->rig, t->rig, m, {}, clip, "cmu.bvh", "rigify.glb").take();
  ASSERT_GT(detected.contacts.size(), 4u);
  // The detected list handed back, less its first contact: what a user who edits it gets.
  RetargetSettings st;
  for (size_t k = 1; k < detected.contacts.size(); ++k)
    st.given_contacts[clip.name].push_back({detected.contacts[k].name, detected.contacts[k].first, detected.contacts[k].last});
  const ClipWork given = prepare_clip(s->rig, t->rig, m, st, clip, "cmu.bvh", "rigify.glb").take();
  ASSERT_EQ(given.contacts.size(), detected.contacts.size() - 1);
  for (size_t k = 0; k < given.contacts.size(); ++k) {
    const FootContact &a = given.contacts[k], &b = detected.contacts[k + 1];
    EXPECT_EQ(a.joint, b.joint);
    EXPECT_EQ(a.first, b.first);
    EXPECT_EQ(a.last, b.last);
    EXPECT_NEAR(a.slide, b.slide, 1e-5f);
  }
  const DenseClip with_given = retarget_clip(given.plan, given.frames, 0, &given.contacts).take();
  const DenseClip with_detected = retarget_clip(detected.plan, detected.frames, 0, &detected.contacts).take();
  // The first contact's frames differ (it is no longer planted), the frames after every contact's end agree.
  const Skeleton& ts = t->character.skeleton;
  const auto wg = world_transforms(ts, with_given), wd = world_transforms(ts, with_detected);
  const int nt = ts.joint_count();
  const FootContact& dropped = detected.contacts.front();
  float moved = 0.0f;
  for (int f = dropped.first; f <= dropped.last; ++f)
    for (int j = 0; j < nt; ++j) moved = std::max(moved, glm::length(glm::vec3(wg[static_cast<size_t>(f) * nt + j][3] - wd[static_cast<size_t>(f) * nt + j][3])));
  EXPECT_GT(moved, 1e-3f * t->rig.frame.height) << "dropping a planted contact changes its frames";
  // A foot the source lacks, and frames beyond the clip.
  RetargetSettings bad;
  bad.given_contacts[clip.name] = {{"LeftPaw", 0, 10}};
  Result<ClipWork> r = prepare_clip(s->rig, t->rig, m, bad, clip, "cmu.bvh", "rigify.glb");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.error().what()).find("cmu.bvh: clip '" + clip.name + "': given contact: the source has no joint 'LeftPaw'"),
            std::string::npos)
      << r.error().what();
  bad.given_contacts[clip.name] = {{"LeftFoot", 10, 1000000}};
  r = prepare_clip(s->rig, t->rig, m, bad, clip, "cmu.bvh", "rigify.glb");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(std::string(r.error().what()).find("are not within the clip's 0-"), std::string::npos) << r.error().what();
}

// Planting (issue 12 item 2): during each contact the target's foot stays where it landed, and the
// blend in and out moves it continuously.
TEST(Planting, PlantedFeetStayWhereTheyLandedAndTheBlendIsContinuous) {
  const auto s = testing::load("cmu_01_01.bvh");
  const auto t = testing::load("rigify_human.glb");
  const ChainMapping m = match_chains(s->rig, t->rig);
  const ClipWork work = prepare_clip(s->rig, t->rig, m, {}, s->character.clips[0], "cmu", "rigify").take();
  const RetargetPlan& plan = work.plan;
  ASSERT_TRUE(plants(plan, work.contacts));
  const DenseClip planted = retarget_clip(plan, work.frames, 0, &work.contacts).take();
  const DenseClip free = retarget_clip(plan, work.frames).take();
  const Skeleton& ts = t->character.skeleton;
  const std::vector<glm::mat4> wp = world_transforms(ts, planted), wf = world_transforms(ts, free);
  const int nt = plan.target_joints;
  const float h = t->rig.frame.height;
  const glm::vec3 up = plan.target_up;
  auto flat = [&](glm::vec3 v) { return v - up * glm::dot(v, up); };
  std::vector<float> travel;
  float worst_jump_planted = 0.0f, worst_jump_free = 0.0f;
  int chains = 0;
  for (const auto& chain : plan.ik_chains) {
    if (!chain.plant) continue;
    ++chains;
    const int end = plan.ik_joints[chain.first + chain.count - 1];
    auto at = [&](const std::vector<glm::mat4>& w, int f) { return glm::vec3(w[static_cast<size_t>(f) * nt + end][3]); };
    for (int f = 1; f < planted.frames; ++f) {
      worst_jump_planted = std::max(worst_jump_planted, glm::length(at(wp, f) - at(wp, f - 1)));
      worst_jump_free = std::max(worst_jump_free, glm::length(at(wf, f) - at(wf, f - 1)));
    }
    for (const FootContact& c : work.contacts) {
      if (c.joint != chain.source_end) continue;
      const int a = c.first + chain.blend_frames, b = c.last - chain.blend_frames;  // full weight
      for (int f = a + 1; f <= b; ++f) travel.push_back(glm::length(flat(at(wp, f) - at(wp, a))) / h);
    }
  }
  ASSERT_EQ(chains, 2);
  ASSERT_FALSE(travel.empty());
  std::sort(travel.begin(), travel.end());
  const float median = travel[travel.size() / 2], p95 = travel[travel.size() * 95 / 100];
  std::printf("planted feet: horizontal travel during full-weight contact frames median %.2e, p95 %.2e of height; "
              "worst frame-to-frame foot jump %.4f planted, %.4f free (of height)\n",
              median, p95, worst_jump_planted / h, worst_jump_free / h);
  EXPECT_LE(median, 1e-4f);  // where the leg reaches its goal, the foot holds to 1e-4 of height
  EXPECT_LE(p95, 1e-3f);
  // Continuous: no jump of a foot beyond the free motion's own by more than 2 % of height.
  EXPECT_LE(worst_jump_planted, worst_jump_free + 0.02f * h);
}


// Planted feet carry the body (RootMotionSettings::follow_plants): on a frame with one foot fully
// planted and no other, the pose is the imitated one moved horizontally (every joint's world
// rotation unchanged, the leg not bent) and the foot is where it landed; without follow_plants the
// same frames bend the leg. The chibi KayKit mannequin, whose imitated feet drift most.
TEST(Planting, PlantedFeetCarryTheBodyInsteadOfBendingTheLeg) {
  const auto s = testing::load("cmu_01_01.bvh");
  const auto t = testing::load("kaykit_mannequin/manny_med_mod.gltf");
  const ChainMapping m = match_chains(s->rig, t->rig);
  const ClipWork work = prepare_clip(s->rig, t->rig, m, {}, s->character.clips[0], "cmu", "kaykit").take();
  RetargetSettings off_settings;
  off_settings.root.follow_plants = false;
  const ClipWork off = prepare_clip(s->rig, t->rig, m, off_settings, s->character.clips[0], "cmu", "kaykit").take();
  const RetargetPlan& plan = work.plan;
  ASSERT_TRUE(plan.root_rules.follow_plants);
  ASSERT_FALSE(off.plan.root_rules.follow_plants);
  const std::vector<glm::vec4> table = plant_targets(plan, work.frames, work.contacts);
  const DenseClip carried = retarget_clip(plan, work.frames, 0, &work.contacts).take();
  const DenseClip bent = retarget_clip(off.plan, off.frames, 0, &off.contacts).take();
  const DenseClip free = retarget_clip(plan, work.frames).take();
  const Skeleton& ts = t->character.skeleton;
  const auto wc = world_transforms(ts, carried), wb = world_transforms(ts, bent), wf = world_transforms(ts, free);
  const int nt = plan.target_joints;
  const size_t row = plant_row(plan), nc = plan.ik_chains.size();
  const float h = t->rig.frame.height;
  auto turn = [&](const std::vector<glm::mat4>& w, int f, int j) {
    const glm::mat3 a(w[static_cast<size_t>(f) * nt + j]), b(wf[static_cast<size_t>(f) * nt + j]);
    float d = 0.0f;
    for (int c = 0; c < 3; ++c) d = std::max(d, glm::length(glm::normalize(a[c]) - glm::normalize(b[c])));
    return d;
  };
  int single = 0, planted_frames = 0;
  float worst_reach = 0.0f;
  float worst_carried = 0.0f, worst_bent = 0.0f, worst_hold = 0.0f, worst_pelvis_jump = 0.0f, worst_free_jump = 0.0f;
  for (int f = 0; f < work.frames.frames; ++f) {
    const glm::vec4* r = table.data() + static_cast<size_t>(f) * row;
    int full = -1, others = 0;
    for (size_t ci = 0; ci < nc; ++ci) {
      if (r[ci].w >= 1.0f && full < 0) full = static_cast<int>(ci);
      else if (r[ci].w > 0.0f) ++others;
    }
    if (f > 0) {
      const int p = plan.target_pelvis;
      auto at = [&](const std::vector<glm::mat4>& w, int g) { return glm::vec3(w[static_cast<size_t>(g) * nt + p][3]); };
      worst_pelvis_jump = std::max(worst_pelvis_jump, glm::length(at(wc, f) - at(wc, f - 1)));
      worst_free_jump = std::max(worst_free_jump, glm::length(at(wf, f) - at(wf, f - 1)));
    }
    // Every foot at full weight reaches its landing point, with two feet planted too: the body moved,
    // so no plant is out of the leg's reach (without follow_plants 6 % of them were, by up to 0.029
    // of height: the knee snapped straight).
    for (size_t ci = 0; ci < nc; ++ci) {
      if (r[ci].w < 1.0f) continue;
      const auto& chain = plan.ik_chains[ci];
      const int end = plan.ik_joints[chain.first + chain.count - 1];
      auto miss = [&](const std::vector<glm::mat4>& w) {
        glm::vec3 d = glm::vec3(w[static_cast<size_t>(f) * nt + end][3]) - glm::vec3(r[ci]);
        return glm::length(d - plan.target_up * glm::dot(d, plan.target_up)) / h;
      };
      worst_reach = std::max(worst_reach, miss(wc));
      ++planted_frames;
    }
    if (full < 0 || others > 0) continue;
    ++single;
    for (int j = 0; j < nt; ++j) {
      worst_carried = std::max(worst_carried, turn(wc, f, j));
      worst_bent = std::max(worst_bent, turn(wb, f, j));
    }
    const auto& chain = plan.ik_chains[full];
    const int end = plan.ik_joints[chain.first + chain.count - 1];
    glm::vec3 d = glm::vec3(wc[static_cast<size_t>(f) * nt + end][3]) - glm::vec3(r[full]);
    d -= plan.target_up * glm::dot(d, plan.target_up);
    worst_hold = std::max(worst_hold, glm::length(d) / h);
  }
  std::printf("%d frames with one foot planted: joint axes off the imitated pose by at most %.2e carried, %.2e bent; foot "
              "%.2e of height from its landing point; pelvis frame-to-frame jump %.4f carried, %.4f free (of height)\n",
              single, worst_carried, worst_bent, worst_hold, worst_pelvis_jump / h, worst_free_jump / h);
  std::printf("%d chain-frames at full weight: farthest from its landing point %.2e of height\n", planted_frames, worst_reach);
  ASSERT_GT(single, 100);
  EXPECT_LE(worst_reach, 1e-3f);
  EXPECT_LE(worst_carried, 1e-4f);  // the imitated pose, moved
  EXPECT_GE(worst_bent, 0.05f);     // without follow_plants the leg bends to reach the plant
  EXPECT_LE(worst_hold, 1e-4f);
  EXPECT_LE(worst_pelvis_jump, worst_free_jump + 0.02f * h);  // the carried body never jumps
}

// Hips level with the legs (RootMotionSettings::level_hips): RobotExpressive's hips stand 0.42 of its
// height apart on legs 0.3 long, CMU's 0.11 apart on legs 0.45 long. Copying CMU's 5 deg sideways
// sway lifted the Robot's higher hip 0.04 of its height and that foot stood in the air for the whole
// walk (median 0.04 above its rest height; the evaluator counted 81 % of contact frames right). With
// the tilt scaled, both feet stand on their planted frames within issue 12's 0.02 of height (CMU's
// own rest pose leaves its right ankle 0.012 of height lower than its left, which is part of what
// remains); a human-proportioned target (rigify) keeps the source's tilt exactly.
TEST(Planting, WideHipsTiltLessSoBothPlantedFeetStand) {
  const auto s = testing::load("cmu_01_01.bvh");
  const auto t = testing::load("RobotExpressive.glb");
  const ChainMapping m = match_chains(s->rig, t->rig);
  RetargetSettings off_settings;
  off_settings.root.level_hips = false;
  const ClipWork on = prepare_clip(s->rig, t->rig, m, {}, s->character.clips[0], "cmu", "robot").take();
  const ClipWork off = prepare_clip(s->rig, t->rig, m, off_settings, s->character.clips[0], "cmu", "robot").take();
  EXPECT_GT(on.plan.pelvis_roll_scale, 0.1f);
  EXPECT_LT(on.plan.pelvis_roll_scale, 0.4f);
  EXPECT_EQ(off.plan.pelvis_roll_scale, 1.0f);
  const Skeleton& ts = t->character.skeleton;
  const float h = t->rig.frame.height;
  // Per planted chain, the median over its full-weight contact frames of the end's height above its
  // rest height, in heights; the larger of the two legs'.
  auto worst_median_lift = [&](const ClipWork& w) {
    const RetargetPlan& plan = w.plan;
    const DenseClip out = retarget_clip(plan, w.frames, 0, &w.contacts).take();
    const std::vector<glm::mat4> world = world_transforms(ts, out);
    float worst = 0.0f;
    int legs = 0;
    for (const auto& chain : plan.ik_chains) {
      if (!chain.plant) continue;
      ++legs;
      const int end = plan.ik_joints[chain.first + chain.count - 1];
      const float rest = glm::dot(glm::vec3(ts.bind_world[end][3]), plan.target_up);
      std::vector<float> lift;
      for (const FootContact& c : w.contacts)
        if (c.joint == chain.source_end)
          for (int f = c.first; f <= c.last; ++f)
            lift.push_back((glm::dot(glm::vec3(world[static_cast<size_t>(f) * plan.target_joints + end][3]), plan.target_up) - rest) / h);
      if (lift.empty()) return 1.0f;
      std::nth_element(lift.begin(), lift.begin() + static_cast<long>(lift.size() / 2), lift.end());
      std::printf("  %s: median %.4f\n", chain.name.c_str(), lift[lift.size() / 2]);
      worst = std::max(worst, std::abs(lift[lift.size() / 2]));
    }
    return legs == 2 ? worst : 1.0f;
  };
  const float level = worst_median_lift(on), tilted = worst_median_lift(off);
  std::printf("RobotExpressive, planted feet's median height above rest (worse leg): %.4f of height with level hips "
              "(roll scale %.2f), %.4f without\n", level, on.plan.pelvis_roll_scale, tilted);
  EXPECT_LE(level, 0.02f);     // issue 12's ground target (measured: 0.005 left, 0.014 right)
  EXPECT_GE(tilted, 0.025f);  // the measurement sees the floating foot (measured: 0.040 right)  // the measurement sees the floating foot

  const auto human = testing::load("rigify_human.glb");
  const ClipWork r = prepare_clip(s->rig, human->rig, match_chains(s->rig, human->rig), {}, s->character.clips[0], "cmu", "rigify").take();
  EXPECT_EQ(r.plan.pelvis_roll_scale, 1.0f);
}

// Toes follow the floor (ChainSettings::toe_floor, off by default): CesiumMan's toe joint rests on
// the floor under the front of its foot, 0.05 of its height below the ankle; CMU's toe joint, the
// ball of the foot, 0.02-0.03 below its ankle. Imitation copies the CMU foot's direction, so
// CesiumMan's foot tips up and its toe stands 0.04-0.05 of its height in the air on planted frames.
// With toe_floor the foot turns about the ankle until the toe stands where the source's does.
TEST(Planting, ToesFollowTheFloorWhenAsked) {
  const auto s = testing::load("cmu_01_01.bvh");
  const auto t = testing::load("cesiumman/CesiumMan.gltf");
  const ChainMapping m = match_chains(s->rig, t->rig);
  RetargetSettings toes;
  toes.defaults.toe_floor = true;
  const ClipWork off = prepare_clip(s->rig, t->rig, m, {}, s->character.clips[0], "cmu", "cesium").take();
  const ClipWork on = prepare_clip(s->rig, t->rig, m, toes, s->character.clips[0], "cmu", "cesium").take();
  const Skeleton& ts = t->character.skeleton;
  const float h = t->rig.frame.height;
  // Per leg, the median over full-weight planted frames of the toe's height above its rest height,
  // the rest pose standing on the target's floor (its lowest rest joint at the floor, as the engine
  // grounds it: CesiumMan's rest toes stand 0.015 of its height above the file's y = 0).
  auto toe_lift = [&](const ClipWork& w, std::vector<float>& per_leg) {
    const RetargetPlan& plan = w.plan;
    float lowest = 3.4e38f;
    for (int j = 0; j < ts.joint_count(); ++j)
      if (!ts.end_site[j]) lowest = std::min(lowest, glm::dot(glm::vec3(ts.bind_world[j][3]), plan.target_up));
    const std::vector<glm::vec4> table = plant_targets(plan, w.frames, w.contacts);
    const DenseClip out = retarget_clip(plan, w.frames, 0, &w.contacts).take();
    const std::vector<glm::mat4> world = world_transforms(ts, out);
    for (size_t ci = 0; ci < plan.ik_chains.size(); ++ci) {
      const auto& chain = plan.ik_chains[ci];
      if (!chain.plant || chain.target_toe < 0) continue;
      const float rest = glm::dot(glm::vec3(ts.bind_world[chain.target_toe][3]), plan.target_up) - lowest + plan.target_floor;
      std::vector<float> lift;
      for (int f = 0; f < w.frames.frames; ++f)
        if (table[static_cast<size_t>(f) * plant_row(plan) + ci].w >= 1.0f)
          lift.push_back((glm::dot(glm::vec3(world[static_cast<size_t>(f) * plan.target_joints + chain.target_toe][3]),
                                   plan.target_up) - rest) / h);
      if (lift.empty()) continue;
      std::nth_element(lift.begin(), lift.begin() + static_cast<long>(lift.size() / 2), lift.end());
      per_leg.push_back(lift[lift.size() / 2]);
    }
  };
  std::vector<float> lifted, floored;
  toe_lift(off, lifted);
  toe_lift(on, floored);
  ASSERT_EQ(lifted.size(), 2u);
  ASSERT_EQ(floored.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    std::printf("CesiumMan leg %zu: planted toe's median height above rest %.4f of height imitated, %.4f on the floor\n", k,
                lifted[k], floored[k]);
    EXPECT_GE(lifted[k], 0.03f);             // the toe in the air (measured 0.044-0.049)
    EXPECT_LE(std::abs(floored[k]), 0.01f);  // on the floor (measured 0.003-0.006: the source toe's own roll)
  }
  EXPECT_FALSE(off.plan.ik_chains.empty());
  for (const auto& c : off.plan.ik_chains) EXPECT_FALSE(c.toe_floor);  // off by default
}

}  // namespace
}  // namespace chainshift

namespace chainshift {
namespace {

// Detection against hand-labelled contacts (tests/data/contacts_*.json, README there: labelled once
// from printed ankle heights and speeds and checked on plots): frames 0-599 of cmu_01_01 (standing,
// three jumps; 120 fps) and the whole in-place KayKit Walking_A (33 frames, 30 fps). Per labelled
// ankle, the frames on which detection and the labels agree (both in contact or both not) are at
// least 90 % of the labelled range (measured: cmu 98.7 % left, 97.8 % right; KayKit 97.0 % left, 100 %
// right: detection starts CMU's landings 1-6 frames later and drops KayKit's one-frame landing at the
// loop's end, shorter than the minimum duration).
TEST(Contacts, DetectionAgreesWithHandLabelledFrames) {
  struct Labelled {
    const char *labels, *reference, *target;
  };
  const Labelled files[] = {{"contacts_cmu_01_01.json", "", "rigify_human.glb"},
                            {"contacts_kaykit_walking_a.json", "kaykit_mannequin/manny_med_mod.gltf", "cesiumman/CesiumMan.gltf"}};
  for (const Labelled& file : files) {
    SCOPED_TRACE(file.labels);
    std::ifstream in(testing::data_path(file.labels));
    ASSERT_TRUE(in.good());
    const nlohmann::json labels = nlohmann::json::parse(in);
    const std::string source = labels.at("source"), clip_name = labels.at("clip");
    const int first = labels.at("frames").at(0), last = labels.at("frames").at(1);
    const auto s = testing::load(source, file.reference);
    const auto t = testing::load(file.target);
    const Clip& clip = s->character.clips[clip_name.empty() ? 0 : s->character.find_clip(clip_name)];
    const ChainMapping m = match_chains(s->rig, t->rig);
    const ClipWork work = prepare_clip(s->rig, t->rig, m, {}, clip, source, file.target).take();
    ASSERT_GT(work.frames.frames, last);
    std::map<std::string, std::vector<std::uint8_t>> labelled, detected;
    for (const auto& c : labels.at("contacts")) {
      auto& frames = labelled[c.at("foot").get<std::string>()];
      frames.resize(static_cast<size_t>(work.frames.frames), 0);
      for (int f = c.at("first").get<int>(); f <= c.at("last").get<int>(); ++f) frames[static_cast<size_t>(f)] = 1;
    }
    ASSERT_EQ(labelled.size(), 2u);
    for (const auto& [foot, frames] : labelled) detected[foot].assign(frames.size(), 0);
    for (const FootContact& c : work.contacts)
      if (auto d = detected.find(c.name); d != detected.end())
        for (int f = c.first; f <= c.last; ++f) d->second[static_cast<size_t>(f)] = 1;
    for (const auto& [foot, frames] : labelled) {
      int agree = 0;
      for (int f = first; f <= last; ++f) agree += frames[static_cast<size_t>(f)] == detected[foot][static_cast<size_t>(f)];
      const double share = static_cast<double>(agree) / (last - first + 1);
      std::printf("%s %s: detection agrees with the labels on %d of %d frames (%.1f %%)\n", source.c_str(), foot.c_str(),
                  agree, last - first + 1, 100.0 * share);
      EXPECT_GE(share, 0.9) << foot;
    }
  }
}

}  // namespace
}  // namespace chainshift
