// chainshift view's Session without a display: a drag-and-drop in the mapping table goes through
// the pick-list's edit (set_pair), so the pair, its score and confidence and the retarget made from
// the mapping are exactly those of the pick-list.
#include <cstring>
#include <memory>

#include <gtest/gtest.h>

#include "../loaded_rig.h"
#include "chainshift/matching.h"
#include "session.h"

namespace chainshift {
namespace {

// CesiumMan onto rigify_human (the view tests' pair), matched with the default weights.
struct Rigs {
  std::unique_ptr<testing::Loaded> source = testing::load("cesiumman/CesiumMan.gltf");
  std::unique_ptr<testing::Loaded> target = testing::load("rigify_human.glb");

  std::unique_ptr<view::Session> session() const {
    auto s = std::make_unique<view::Session>(source->character, target->character, source->rig, target->rig,
                                             view::SessionFiles{"cesiumman.gltf", "rigify_human.glb", "", ""}, cli::RunInputs{});
    s->mapping = match_chains(source->rig, target->rig, s->weights);
    return s;
  }
  int target_chain(const char* name) const { return target->rig.armature.find_chain(name); }
  int source_chain(const char* name) const { return source->rig.armature.find_chain(name); }
};

void expect_same_mapping(const ChainMapping& a, const ChainMapping& b) {
  ASSERT_EQ(a.pairs.size(), b.pairs.size());
  for (size_t i = 0; i < a.pairs.size(); ++i) {
    SCOPED_TRACE(i);
    EXPECT_EQ(a.pairs[i].target_chain, b.pairs[i].target_chain);
    EXPECT_EQ(a.pairs[i].source_chain, b.pairs[i].source_chain);
    EXPECT_EQ(a.pairs[i].score, b.pairs[i].score);
    EXPECT_EQ(a.pairs[i].confidence, b.pairs[i].confidence);
  }
}

void expect_same_result(const view::Session& a, const view::Session& b) {
  const DenseClip& x = a.result();
  const DenseClip& y = b.result();
  ASSERT_EQ(x.frames, y.frames);
  ASSERT_EQ(x.local.size(), y.local.size());
  EXPECT_EQ(std::memcmp(x.local.data(), y.local.data(), x.local.size() * sizeof(Transform)), 0);
}

TEST(ViewSession, DroppingASourceChainOntoARowIsThePickListsEdit) {
  const Rigs rigs;
  const int shoulder = rigs.target_chain("shoulder.L"), palm = rigs.target_chain("palm.01.L");
  const int left_arm = rigs.source_chain("Skeleton_arm_joint_L__4_"), right_arm = rigs.source_chain("Skeleton_arm_joint_R");
  ASSERT_GE(shoulder, 0);
  ASSERT_GE(palm, 0);
  ASSERT_GE(left_arm, 0);
  ASSERT_GE(right_arm, 0);
  auto picked = rigs.session(), dropped = rigs.session();
  ASSERT_EQ(picked->mapping.pairs[static_cast<size_t>(shoulder)].source_chain, left_arm);
  ASSERT_EQ(picked->mapping.pairs[static_cast<size_t>(palm)].source_chain, -1);

  // A chip from the list onto a paired row and onto an unpaired one.
  picked->set_pair(shoulder, right_arm);
  picked->set_pair(palm, left_arm);
  EXPECT_TRUE(dropped->drop_pair({right_arm, -1}, shoulder));
  EXPECT_TRUE(dropped->drop_pair({left_arm, -1}, palm));
  expect_same_mapping(picked->mapping, dropped->mapping);
  EXPECT_EQ(dropped->mapping.pairs[static_cast<size_t>(shoulder)].source_chain, right_arm);
  EXPECT_LT(dropped->mapping.pairs[static_cast<size_t>(shoulder)].confidence, 0.0f);  // the left arm scores higher
  ASSERT_TRUE(picked->update().ok());
  ASSERT_TRUE(dropped->update().ok());
  expect_same_result(*picked, *dropped);
}

TEST(ViewSession, TheUnpairedChipAndZoneClearARowAsThePickListsNoneDoes) {
  const Rigs rigs;
  const int thigh = rigs.target_chain("thigh.L"), spine = rigs.target_chain("spine");
  auto picked = rigs.session(), dropped = rigs.session();
  const ChainMapping matched = dropped->mapping;
  ASSERT_GE(matched.pairs[static_cast<size_t>(thigh)].source_chain, 0);
  ASSERT_GE(matched.pairs[static_cast<size_t>(spine)].source_chain, 0);

  // A chip from the list dropped on the "unpaired" zone edits nothing.
  EXPECT_FALSE(dropped->drop_pair({matched.pairs[static_cast<size_t>(thigh)].source_chain, -1}, -1));
  expect_same_mapping(matched, dropped->mapping);

  picked->set_pair(thigh, -1);
  picked->set_pair(spine, -1);
  EXPECT_TRUE(dropped->drop_pair({-1, -1}, thigh));  // the "unpaired" chip onto a row
  const view::PairDrag row{matched.pairs[static_cast<size_t>(spine)].source_chain, spine};
  EXPECT_TRUE(dropped->drop_pair(row, -1));  // a row onto the "unpaired" zone
  expect_same_mapping(picked->mapping, dropped->mapping);
  EXPECT_EQ(dropped->mapping.pairs[static_cast<size_t>(thigh)].source_chain, -1);
  EXPECT_EQ(dropped->mapping.pairs[static_cast<size_t>(spine)].score, 0.0f);
  ASSERT_TRUE(picked->update().ok());
  ASSERT_TRUE(dropped->update().ok());
  expect_same_result(*picked, *dropped);
}

TEST(ViewSession, ARowDroppedOnAnotherGivesThatRowItsSourceChain) {
  const Rigs rigs;
  const int from = rigs.target_chain("thigh.R"), onto = rigs.target_chain("toe.R");
  auto picked = rigs.session(), dropped = rigs.session();
  const int source = dropped->mapping.pairs[static_cast<size_t>(from)].source_chain;
  ASSERT_GE(source, 0);
  picked->set_pair(onto, source);
  EXPECT_TRUE(dropped->drop_pair({source, from}, onto));
  expect_same_mapping(picked->mapping, dropped->mapping);
  EXPECT_EQ(dropped->mapping.pairs[static_cast<size_t>(from)].source_chain, source);  // the row dragged from keeps its pair
  EXPECT_EQ(dropped->mapping.pairs[static_cast<size_t>(onto)].source_chain, source);
}

}  // namespace
}  // namespace chainshift
