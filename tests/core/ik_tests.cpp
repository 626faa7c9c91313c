// docs/method.md §7.8: each solver reaches reachable goals to 1e-4 of chain length, preserves bone lengths,
// and handles unreachable and degenerate goals without NaN.
#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <vector>

#include "chainshift/ik.h"

namespace chainshift {
namespace {

struct TestChain {
  std::vector<glm::vec3> points;
  std::vector<float> lengths;
  float total = 0.0f;
};

TestChain zigzag(float scale) {
  TestChain c;
  c.points = {{0, 0, 0}, {0, 1, 0.2f}, {0.3f, 2, 0.1f}, {0.2f, 2.8f, 0.4f}};
  for (auto& p : c.points) p *= scale;
  for (size_t k = 0; k + 1 < c.points.size(); ++k) {
    c.lengths.push_back(glm::length(c.points[k + 1] - c.points[k]));
    c.total += c.lengths.back();
  }
  return c;
}

bool finite(const std::vector<glm::vec3>& p) {
  for (const auto& v : p)
    if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z)) return false;
  return true;
}

void expect_lengths_kept(const TestChain& c, const std::vector<glm::vec3>& p) {
  for (size_t k = 0; k + 1 < p.size(); ++k)
    EXPECT_NEAR(glm::length(p[k + 1] - p[k]), c.lengths[k], 1e-5f * c.total) << "bone " << k;
}

class SolverTest : public ::testing::TestWithParam<Solver> {};

TEST_P(SolverTest, ReachesReachableGoalsInAnyUnitAndKeepsBoneLengths) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (float scale : {1.0f, 100.0f, 0.01f}) {  // metres, centimetres, and tiny: tolerances are relative
    for (int trial = 0; trial < 50; ++trial) {
      TestChain c = zigzag(scale);
      glm::vec3 dir(u(rng), u(rng), u(rng));
      if (glm::length(dir) < 0.1f) continue;
      const glm::vec3 goal = glm::normalize(dir) * c.total * (0.3f + 0.6f * std::abs(u(rng)));
      std::vector<glm::vec3> p = c.points;
      IkParams params;
      params.iterations = 200;
      solve_ik(GetParam(), p, c.lengths, goal, params);
      ASSERT_TRUE(finite(p));
      EXPECT_EQ(p[0], c.points[0]) << "the chain root moved";
      EXPECT_LE(glm::length(p.back() - goal), 1e-4f * c.total) << "scale " << scale << " trial " << trial;
      expect_lengths_kept(c, p);
    }
  }
}

TEST_P(SolverTest, UnreachableGoalGivesAStraightChainPointingAtIt) {
  TestChain c = zigzag(1.0f);
  const glm::vec3 goal(10, 3, -2);
  std::vector<glm::vec3> p = c.points;
  solve_ik(GetParam(), p, c.lengths, goal, {});
  ASSERT_TRUE(finite(p));
  const glm::vec3 dir = glm::normalize(goal);
  for (size_t k = 1; k < p.size(); ++k) EXPECT_GT(glm::dot(glm::normalize(p[k] - p[0]), dir), 1.0f - 1e-5f);
  expect_lengths_kept(c, p);
}

TEST_P(SolverTest, DegenerateInputsGiveNoNaN) {
  // Goal at the root.
  {
    TestChain c = zigzag(1.0f);
    std::vector<glm::vec3> p = c.points;
    solve_ik(GetParam(), p, c.lengths, c.points[0], {});
    EXPECT_TRUE(finite(p));
    expect_lengths_kept(c, p);
  }
  // A zero-length bone in the middle and a straight chain with the goal straight behind it.
  {
    TestChain c;
    c.points = {{0, 0, 0}, {0, 1, 0}, {0, 1, 0}, {0, 2, 0}};
    c.lengths = {1, 0, 1};
    c.total = 2;
    std::vector<glm::vec3> p = c.points;
    solve_ik(GetParam(), p, c.lengths, glm::vec3(0, -1.5f, 0), {});
    EXPECT_TRUE(finite(p));
    expect_lengths_kept(c, p);
  }
  // All bones zero length.
  {
    std::vector<glm::vec3> p(3, glm::vec3(1, 2, 3));
    std::vector<float> l(2, 0.0f);
    solve_ik(GetParam(), p, l, glm::vec3(5, 5, 5), {});
    EXPECT_TRUE(finite(p));
    EXPECT_EQ(p[2], glm::vec3(1, 2, 3));
  }
}

INSTANTIATE_TEST_SUITE_P(AllSolvers, SolverTest, ::testing::Values(Solver::kFabrik, Solver::kCcd, Solver::kJacobian),
                         [](const auto& info) {
                           return std::string(info.param == Solver::kFabrik ? "Fabrik" : info.param == Solver::kCcd ? "Ccd" : "Jacobian");
                         });

TEST(ShortestArc, MapsDirectionsIncludingAntiparallelAndZero) {
  const glm::vec3 a(1, 0, 0);
  for (const glm::vec3& b : {glm::vec3(0, 1, 0), glm::vec3(-1, 0, 0), glm::vec3(0.3f, -0.2f, 0.9f), glm::vec3(1, 1e-7f, 0)}) {
    const glm::quat q = shortest_arc(a, b);
    const glm::vec3 r = q * a;
    EXPECT_NEAR(glm::length(r - glm::normalize(b)), 0.0f, 1e-5f);
  }
  const glm::quat id = shortest_arc(glm::vec3(0), a);
  EXPECT_FLOAT_EQ(id.w, 1.0f);
}

}  // namespace
}  // namespace chainshift
