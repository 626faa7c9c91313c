#include "chainshift/hungarian.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <limits>
#include <random>
#include <utility>
#include <vector>

namespace chainshift {
namespace {

double at(const std::vector<double>& score, int cols, int r, int c) {
  return score[static_cast<std::size_t>(r) * static_cast<std::size_t>(cols) +
               static_cast<std::size_t>(c)];
}

// Checks everything the contract promises about shape, independent of optimality.
void expect_well_formed(const Assignment& a, const std::vector<double>& score, int rows,
                        int cols) {
  ASSERT_EQ(a.row_to_col.size(), static_cast<std::size_t>(rows));
  ASSERT_EQ(a.col_to_row.size(), static_cast<std::size_t>(cols));
  int matched = 0;
  double total = 0;
  for (int r = 0; r < rows; ++r) {
    const int c = a.row_to_col[static_cast<std::size_t>(r)];
    ASSERT_GE(c, -1);
    ASSERT_LT(c, cols);
    if (c < 0) continue;
    ++matched;
    EXPECT_EQ(a.col_to_row[static_cast<std::size_t>(c)], r);
    total += at(score, cols, r, c);
  }
  for (int c = 0; c < cols; ++c) {
    const int r = a.col_to_row[static_cast<std::size_t>(c)];
    ASSERT_GE(r, -1);
    ASSERT_LT(r, rows);
    if (r >= 0) {
      EXPECT_EQ(a.row_to_col[static_cast<std::size_t>(r)], c);
    }
  }
  EXPECT_EQ(matched, std::min(rows, cols));
  EXPECT_DOUBLE_EQ(a.total, total);
}

// Exhaustive maximum over all matchings of size min(rows, cols) that contain every forced pair.
// Recurses over the short side, picking a distinct long-side partner for each entry.
double brute_force_max(const std::vector<double>& score, int rows, int cols,
                       const std::vector<std::pair<int, int>>& forced = {}) {
  const bool wide = rows <= cols;
  const int short_n = wide ? rows : cols;
  const int long_n = wide ? cols : rows;
  std::vector<int> forced_partner_of_short(static_cast<std::size_t>(short_n), -1);
  std::vector<int> forced_partner_of_long(static_cast<std::size_t>(long_n), -1);
  for (const auto& [r, c] : forced) {
    const int s = wide ? r : c;
    const int l = wide ? c : r;
    forced_partner_of_short[static_cast<std::size_t>(s)] = l;
    forced_partner_of_long[static_cast<std::size_t>(l)] = s;
  }
  const auto value = [&](int s, int l) {
    return wide ? at(score, cols, s, l) : at(score, cols, l, s);
  };
  std::vector<char> taken(static_cast<std::size_t>(long_n), 0);
  double best = -std::numeric_limits<double>::infinity();
  const auto recurse = [&](auto&& self, int s, double sum) -> void {
    if (s == short_n) {
      best = std::max(best, sum);
      return;
    }
    for (int l = 0; l < long_n; ++l) {
      if (taken[static_cast<std::size_t>(l)]) continue;
      const int fs = forced_partner_of_short[static_cast<std::size_t>(s)];
      const int fl = forced_partner_of_long[static_cast<std::size_t>(l)];
      if (fs >= 0 && fs != l) continue;
      if (fl >= 0 && fl != s) continue;
      taken[static_cast<std::size_t>(l)] = 1;
      self(self, s + 1, sum + value(s, l));
      taken[static_cast<std::size_t>(l)] = 0;
    }
  };
  recurse(recurse, 0, 0.0);
  return short_n == 0 ? 0.0 : best;
}

// Independent oracle for sizes too large to enumerate: successive shortest paths with
// Bellman-Ford on the residual graph (min-cost flow of value min(rows, cols), cost = -score).
double reference_max(const std::vector<double>& score, int rows, int cols) {
  const int k = std::min(rows, cols);
  std::vector<int> row_to_col(static_cast<std::size_t>(rows), -1);
  std::vector<int> col_to_row(static_cast<std::size_t>(cols), -1);
  const double kInf = std::numeric_limits<double>::infinity();
  for (int step = 0; step < k; ++step) {
    // Nodes: rows 0..rows-1, columns rows..rows+cols-1. Distances start at the free rows.
    const int n = rows + cols;
    std::vector<double> dist(static_cast<std::size_t>(n), kInf);
    std::vector<int> prev(static_cast<std::size_t>(n), -1);
    for (int r = 0; r < rows; ++r) {
      if (row_to_col[static_cast<std::size_t>(r)] < 0) dist[static_cast<std::size_t>(r)] = 0;
    }
    for (int iter = 0; iter < n; ++iter) {
      bool changed = false;
      for (int r = 0; r < rows; ++r) {
        const double dr = dist[static_cast<std::size_t>(r)];
        if (dr == kInf) continue;
        for (int c = 0; c < cols; ++c) {
          if (row_to_col[static_cast<std::size_t>(r)] == c) continue;
          const double nd = dr - at(score, cols, r, c);
          if (nd < dist[static_cast<std::size_t>(rows + c)]) {
            dist[static_cast<std::size_t>(rows + c)] = nd;
            prev[static_cast<std::size_t>(rows + c)] = r;
            changed = true;
          }
        }
      }
      for (int c = 0; c < cols; ++c) {
        const int r = col_to_row[static_cast<std::size_t>(c)];
        const double dc = dist[static_cast<std::size_t>(rows + c)];
        if (r < 0 || dc == kInf) continue;
        const double nd = dc + at(score, cols, r, c);
        if (nd < dist[static_cast<std::size_t>(r)]) {
          dist[static_cast<std::size_t>(r)] = nd;
          prev[static_cast<std::size_t>(r)] = rows + c;
          changed = true;
        }
      }
      if (!changed) break;
    }
    int best_c = -1;
    for (int c = 0; c < cols; ++c) {
      if (col_to_row[static_cast<std::size_t>(c)] >= 0) continue;
      if (best_c < 0 || dist[static_cast<std::size_t>(rows + c)] <
                            dist[static_cast<std::size_t>(rows + best_c)]) {
        best_c = c;
      }
    }
    // Walk back along the alternating path, flipping it.
    int c = best_c;
    while (true) {
      const int r = prev[static_cast<std::size_t>(rows + c)];
      const int old_c = row_to_col[static_cast<std::size_t>(r)];
      row_to_col[static_cast<std::size_t>(r)] = c;
      col_to_row[static_cast<std::size_t>(c)] = r;
      if (old_c < 0) break;
      c = old_c;
    }
  }
  double total = 0;
  for (int r = 0; r < rows; ++r) {
    const int c = row_to_col[static_cast<std::size_t>(r)];
    if (c >= 0) total += at(score, cols, r, c);
  }
  return total;
}

std::vector<double> random_real(std::mt19937& rng, int rows, int cols, double lo, double hi) {
  std::uniform_real_distribution<double> dist(lo, hi);
  std::vector<double> s(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  for (double& x : s) x = dist(rng);
  return s;
}

std::vector<double> random_int(std::mt19937& rng, int rows, int cols, int lo, int hi) {
  std::uniform_int_distribution<int> dist(lo, hi);
  std::vector<double> s(static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  for (double& x : s) x = dist(rng);
  return s;
}

std::vector<double> transpose(const std::vector<double>& s, int rows, int cols) {
  std::vector<double> t(s.size());
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) {
      t[static_cast<std::size_t>(c) * static_cast<std::size_t>(rows) +
        static_cast<std::size_t>(r)] = at(s, cols, r, c);
    }
  }
  return t;
}

// ---------------------------------------------------------------------------------------------
// Degenerate sizes.

TEST(HungarianTest, ZeroByZero) {
  const Assignment a = solve_assignment_max({}, 0, 0);
  EXPECT_TRUE(a.row_to_col.empty());
  EXPECT_TRUE(a.col_to_row.empty());
  EXPECT_EQ(a.total, 0.0);
}

TEST(HungarianTest, ZeroRows) {
  const Assignment a = solve_assignment_max({}, 0, 4);
  EXPECT_TRUE(a.row_to_col.empty());
  EXPECT_EQ(a.col_to_row, std::vector<int>(4, -1));
  EXPECT_EQ(a.total, 0.0);
}

TEST(HungarianTest, ZeroCols) {
  const Assignment a = solve_assignment_max({}, 3, 0);
  EXPECT_EQ(a.row_to_col, std::vector<int>(3, -1));
  EXPECT_TRUE(a.col_to_row.empty());
  EXPECT_EQ(a.total, 0.0);
}

TEST(HungarianTest, SingleCell) {
  const Assignment a = solve_assignment_max({-2.5}, 1, 1);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{0}));
  EXPECT_EQ(a.col_to_row, (std::vector<int>{0}));
  EXPECT_EQ(a.total, -2.5);
}

TEST(HungarianTest, SingleRowPicksBestColumn) {
  const Assignment a = solve_assignment_max({1, 7, 3, 7, -1}, 1, 5);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{1}));  // the tie with column 3 goes to the lower index
  EXPECT_EQ(a.col_to_row, (std::vector<int>{-1, 0, -1, -1, -1}));
  EXPECT_EQ(a.total, 7.0);
}

TEST(HungarianTest, SingleColumnPicksBestRow) {
  const Assignment a = solve_assignment_max({1, 7, 3, 7, -1}, 5, 1);
  EXPECT_EQ(a.col_to_row, (std::vector<int>{1}));
  EXPECT_EQ(a.row_to_col, (std::vector<int>{-1, 0, -1, -1, -1}));
  EXPECT_EQ(a.total, 7.0);
}

// ---------------------------------------------------------------------------------------------
// Known small cases.

TEST(HungarianTest, BeatsGreedy) {
  // Greedy takes the 10 and is left with 1; the optimum pairs the two 9s.
  const std::vector<double> s = {10, 9,
                                 9, 1};
  const Assignment a = solve_assignment_max(s, 2, 2);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{1, 0}));
  EXPECT_EQ(a.col_to_row, (std::vector<int>{1, 0}));
  EXPECT_EQ(a.total, 18.0);
}

TEST(HungarianTest, KnownSquare) {
  const std::vector<double> s = {7, 5, 3,
                                 2, 8, 1,
                                 4, 6, 9};
  const Assignment a = solve_assignment_max(s, 3, 3);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(a.total, 24.0);
}

TEST(HungarianTest, KnownSquareAntiDiagonal) {
  const std::vector<double> s = {1, 2, 9,
                                 3, 8, 4,
                                 7, 5, 6};
  const Assignment a = solve_assignment_max(s, 3, 3);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{2, 1, 0}));
  EXPECT_EQ(a.total, 24.0);
}

TEST(HungarianTest, KnownWide) {
  const std::vector<double> s = {1, 5, 3,
                                 4, 5, 2};
  const Assignment a = solve_assignment_max(s, 2, 3);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{1, 0}));
  EXPECT_EQ(a.col_to_row, (std::vector<int>{1, 0, -1}));
  EXPECT_EQ(a.total, 9.0);
}

TEST(HungarianTest, KnownTall) {
  const std::vector<double> s = {1, 4,
                                 5, 5,
                                 3, 2};
  const Assignment a = solve_assignment_max(s, 3, 2);
  EXPECT_EQ(a.col_to_row, (std::vector<int>{1, 0}));
  EXPECT_EQ(a.row_to_col, (std::vector<int>{1, 0, -1}));
  EXPECT_EQ(a.total, 9.0);
}

TEST(HungarianTest, TallMatrixUsesBestRowsNotFirstRows) {
  // The best two rows are the last two; the first rows must be left out.
  const std::vector<double> s = {0, 0,
                                 1, 0,
                                 50, 1,
                                 2, 60};
  const Assignment a = solve_assignment_max(s, 4, 2);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{-1, -1, 0, 1}));
  EXPECT_EQ(a.total, 110.0);
}

// ---------------------------------------------------------------------------------------------
// Negative scores: every short-side entry is still matched.

TEST(HungarianTest, AllNegativeStillFullyAssigned) {
  const std::vector<double> s = {-5, -1, -9,
                                 -2, -8, -3,
                                 -7, -4, -6};
  const Assignment a = solve_assignment_max(s, 3, 3);
  expect_well_formed(a, s, 3, 3);
  // Candidates: (1,2,..) -> best is row0->1 (-1), row1->0 (-2), row2->2 (-6) = -9.
  EXPECT_EQ(a.row_to_col, (std::vector<int>{1, 0, 2}));
  EXPECT_EQ(a.total, -9.0);
  EXPECT_EQ(a.total, brute_force_max(s, 3, 3));
}

TEST(HungarianTest, NegativeWideAndTall) {
  std::mt19937 rng(1234);
  for (int trial = 0; trial < 50; ++trial) {
    for (const auto& [rows, cols] : std::vector<std::pair<int, int>>{{3, 5}, {5, 3}, {4, 4}}) {
      const std::vector<double> s = random_real(rng, rows, cols, -100.0, -1.0);
      const Assignment a = solve_assignment_max(s, rows, cols);
      expect_well_formed(a, s, rows, cols);
      EXPECT_NEAR(a.total, brute_force_max(s, rows, cols), 1e-9);
    }
  }
}

TEST(HungarianTest, LargeMagnitudeOffsetsDoNotChangeTheMatching) {
  // Adding a constant to every score adds min(rows, cols) * constant to every full matching.
  const std::vector<double> s = {7, 5, 3, 1,
                                 2, 8, 1, 0,
                                 4, 6, 9, 2};
  const Assignment base = solve_assignment_max(s, 3, 4);
  for (const double offset : {-1e9, -1e6, 1e6, 1e9}) {
    std::vector<double> shifted = s;
    for (double& x : shifted) x += offset;
    const Assignment a = solve_assignment_max(shifted, 3, 4);
    EXPECT_EQ(a.row_to_col, base.row_to_col) << "offset " << offset;
    EXPECT_EQ(a.total, base.total + 3 * offset);
  }
}

// ---------------------------------------------------------------------------------------------
// Exhaustive comparison against brute force.

TEST(HungarianTest, RandomRealMatchesBruteForce) {
  std::mt19937 rng(20240613);
  int cases = 0;
  for (int rows = 1; rows <= 7; ++rows) {
    for (int cols = 1; cols <= 7; ++cols) {
      const int trials = std::max(rows, cols) >= 7 ? 10 : 30;
      for (int t = 0; t < trials; ++t) {
        const std::vector<double> s = random_real(rng, rows, cols, -10.0, 10.0);
        const Assignment a = solve_assignment_max(s, rows, cols);
        expect_well_formed(a, s, rows, cols);
        EXPECT_NEAR(a.total, brute_force_max(s, rows, cols), 1e-9)
            << rows << "x" << cols << " trial " << t;
        ++cases;
      }
    }
  }
  EXPECT_GT(cases, 1000);
}

TEST(HungarianTest, RandomIntegerMatchesBruteForceExactly) {
  // Small integer ranges give many ties and many equally optimal matchings.
  std::mt19937 rng(7);
  for (int rows = 1; rows <= 7; ++rows) {
    for (int cols = 1; cols <= 7; ++cols) {
      for (int t = 0; t < 20; ++t) {
        const std::vector<double> s = random_int(rng, rows, cols, -3, 3);
        const Assignment a = solve_assignment_max(s, rows, cols);
        expect_well_formed(a, s, rows, cols);
        EXPECT_EQ(a.total, brute_force_max(s, rows, cols)) << rows << "x" << cols << " trial " << t;
      }
    }
  }
}

TEST(HungarianTest, MediumSizesMatchReferenceSolver) {
  std::mt19937 rng(99);
  for (const auto& [rows, cols] :
       std::vector<std::pair<int, int>>{{8, 8}, {10, 17}, {17, 10}, {25, 25}, {12, 40}, {40, 12}}) {
    for (int t = 0; t < 5; ++t) {
      const std::vector<double> s = random_int(rng, rows, cols, -1000, 1000);
      const Assignment a = solve_assignment_max(s, rows, cols);
      expect_well_formed(a, s, rows, cols);
      EXPECT_EQ(a.total, reference_max(s, rows, cols)) << rows << "x" << cols;
    }
  }
}

TEST(HungarianTest, TransposeGivesSameTotal) {
  std::mt19937 rng(5);
  for (const auto& [rows, cols] :
       std::vector<std::pair<int, int>>{{1, 9}, {6, 7}, {30, 45}, {64, 64}, {3, 100}}) {
    const std::vector<double> s = random_int(rng, rows, cols, -50, 50);
    const Assignment a = solve_assignment_max(s, rows, cols);
    const Assignment b = solve_assignment_max(transpose(s, rows, cols), cols, rows);
    expect_well_formed(a, s, rows, cols);
    EXPECT_EQ(a.total, b.total) << rows << "x" << cols;
  }
}

TEST(HungarianTest, LargeSquareIsLocallyOptimal) {
  // No brute force at this size: check that no two assigned rows gain by swapping columns and no
  // assigned row gains by moving to a free column.
  std::mt19937 rng(31337);
  const int rows = 150;
  const int cols = 200;
  const std::vector<double> s = random_real(rng, rows, cols, 0.0, 1.0);
  const Assignment a = solve_assignment_max(s, rows, cols);
  expect_well_formed(a, s, rows, cols);
  for (int r1 = 0; r1 < rows; ++r1) {
    const int c1 = a.row_to_col[static_cast<std::size_t>(r1)];
    for (int r2 = r1 + 1; r2 < rows; ++r2) {
      const int c2 = a.row_to_col[static_cast<std::size_t>(r2)];
      const double now = at(s, cols, r1, c1) + at(s, cols, r2, c2);
      const double swapped = at(s, cols, r1, c2) + at(s, cols, r2, c1);
      ASSERT_LE(swapped, now + 1e-12);
    }
    for (int c = 0; c < cols; ++c) {
      if (a.col_to_row[static_cast<std::size_t>(c)] >= 0) continue;
      ASSERT_LE(at(s, cols, r1, c), at(s, cols, r1, c1) + 1e-12);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Deterministic tie-breaking.

TEST(HungarianTest, AllEqualGivesDiagonal) {
  for (const auto& [rows, cols] :
       std::vector<std::pair<int, int>>{{1, 1}, {4, 4}, {2, 5}, {5, 2}, {7, 7}}) {
    const std::vector<double> s(static_cast<std::size_t>(rows * cols), 3.0);
    const Assignment a = solve_assignment_max(s, rows, cols);
    expect_well_formed(a, s, rows, cols);
    for (int r = 0; r < rows; ++r) {
      EXPECT_EQ(a.row_to_col[static_cast<std::size_t>(r)], r < cols ? r : -1)
          << rows << "x" << cols << " row " << r;
    }
    for (int c = 0; c < cols; ++c) {
      EXPECT_EQ(a.col_to_row[static_cast<std::size_t>(c)], c < rows ? c : -1);
    }
  }
}

TEST(HungarianTest, TiedOptimaPreferLowerIndices) {
  // Both {0->0, 1->1} and {0->1, 1->0} score 2; row 0 is inserted first and takes column 0.
  const std::vector<double> s = {1, 1,
                                 1, 1};
  EXPECT_EQ(solve_assignment_max(s, 2, 2).row_to_col, (std::vector<int>{0, 1}));
  // Row 0 ties between columns 1 and 2 (column 0 is worse); the lower index wins.
  const std::vector<double> w = {0, 5, 5};
  EXPECT_EQ(solve_assignment_max(w, 1, 3).row_to_col, (std::vector<int>{1}));
  // Tall: columns are the short side and are inserted in order.
  const std::vector<double> t = {0, 2, 4, 2, 4, 2};
  const Assignment a = solve_assignment_max(t, 3, 2);
  // Column 0 ties between rows 1 and 2 and takes row 1; column 1 then ties between rows 0 and 2
  // and takes row 0.
  EXPECT_EQ(a.total, 6.0);
  EXPECT_EQ(a.col_to_row, (std::vector<int>{1, 0}));
}

TEST(HungarianTest, RepeatedAndCopiedInputsGiveIdenticalResults) {
  std::mt19937 rng(42);
  for (int t = 0; t < 40; ++t) {
    const int rows = 1 + t % 7;
    const int cols = 1 + (t / 7) % 7;
    const std::vector<double> s = random_int(rng, rows, cols, 0, 1);  // ties everywhere
    const Assignment first = solve_assignment_max(s, rows, cols);
    const std::vector<double> copy = s;
    for (int k = 0; k < 3; ++k) {
      const Assignment again = solve_assignment_max(copy, rows, cols);
      EXPECT_EQ(again.row_to_col, first.row_to_col);
      EXPECT_EQ(again.col_to_row, first.col_to_row);
      EXPECT_EQ(again.total, first.total);
    }
  }
}

// ---------------------------------------------------------------------------------------------
// Forced pairs.

TEST(HungarianForcedTest, NoForcedPairsEqualsPlainSolve) {
  std::mt19937 rng(3);
  for (int t = 0; t < 30; ++t) {
    const int rows = 1 + t % 6;
    const int cols = 1 + (t * 5) % 6;
    const std::vector<double> s = random_int(rng, rows, cols, -4, 4);
    const Assignment plain = solve_assignment_max(s, rows, cols);
    const Assignment forced = solve_assignment_max_with_forced(s, rows, cols, {});
    EXPECT_EQ(forced.row_to_col, plain.row_to_col);
    EXPECT_EQ(forced.col_to_row, plain.col_to_row);
    EXPECT_EQ(forced.total, plain.total);
  }
}

TEST(HungarianForcedTest, SuboptimalForcedPairIsKept) {
  const std::vector<double> s = {10, 9,
                                 9, 1};
  const Assignment a = solve_assignment_max_with_forced(s, 2, 2, {{0, 0}});
  EXPECT_EQ(a.row_to_col, (std::vector<int>{0, 1}));
  EXPECT_EQ(a.col_to_row, (std::vector<int>{0, 1}));
  EXPECT_EQ(a.total, 11.0);
}

TEST(HungarianForcedTest, RootPairForcedRestSolved) {
  // Row 0 would like column 1, but the roots (row 2, column 1) are forced together.
  const std::vector<double> s = {1, 9, 2, 0,
                                 8, 7, 1, 0,
                                 0, 3, 0, 0};
  const Assignment a = solve_assignment_max_with_forced(s, 3, 4, {{2, 1}});
  expect_well_formed(a, s, 3, 4);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{2, 0, 1}));
  EXPECT_EQ(a.total, 3.0 + 2.0 + 8.0);
}

TEST(HungarianForcedTest, AllPairsForced) {
  const std::vector<double> s = {1, 2, 3,
                                 4, 5, 6};
  const Assignment a = solve_assignment_max_with_forced(s, 2, 3, {{1, 0}, {0, 2}});
  EXPECT_EQ(a.row_to_col, (std::vector<int>{2, 0}));
  EXPECT_EQ(a.col_to_row, (std::vector<int>{1, -1, 0}));
  EXPECT_EQ(a.total, 7.0);
}

TEST(HungarianForcedTest, ForcedOnEmptyMatrices) {
  const Assignment a = solve_assignment_max_with_forced({}, 0, 0, {});
  EXPECT_TRUE(a.row_to_col.empty());
  EXPECT_EQ(a.total, 0.0);
  const Assignment b = solve_assignment_max_with_forced({}, 2, 0, {});
  EXPECT_EQ(b.row_to_col, std::vector<int>(2, -1));
}

TEST(HungarianForcedTest, RandomMatchesConstrainedBruteForce) {
  std::mt19937 rng(2718);
  for (int rows = 1; rows <= 6; ++rows) {
    for (int cols = 1; cols <= 6; ++cols) {
      for (int t = 0; t < 15; ++t) {
        const std::vector<double> s = random_real(rng, rows, cols, -10.0, 10.0);
        // A random set of disjoint forced pairs, 0..min(rows, cols) of them.
        std::vector<int> row_perm(static_cast<std::size_t>(rows));
        std::vector<int> col_perm(static_cast<std::size_t>(cols));
        for (int i = 0; i < rows; ++i) row_perm[static_cast<std::size_t>(i)] = i;
        for (int i = 0; i < cols; ++i) col_perm[static_cast<std::size_t>(i)] = i;
        std::shuffle(row_perm.begin(), row_perm.end(), rng);
        std::shuffle(col_perm.begin(), col_perm.end(), rng);
        const int k = std::uniform_int_distribution<int>(0, std::min(rows, cols))(rng);
        std::vector<std::pair<int, int>> forced;
        for (int i = 0; i < k; ++i) {
          forced.emplace_back(row_perm[static_cast<std::size_t>(i)],
                              col_perm[static_cast<std::size_t>(i)]);
        }
        const Assignment a = solve_assignment_max_with_forced(s, rows, cols, forced);
        expect_well_formed(a, s, rows, cols);
        for (const auto& [r, c] : forced) {
          EXPECT_EQ(a.row_to_col[static_cast<std::size_t>(r)], c);
        }
        EXPECT_NEAR(a.total, brute_force_max(s, rows, cols, forced), 1e-9)
            << rows << "x" << cols << " trial " << t << " forced " << k;
        // Forcing can only lose score.
        EXPECT_LE(a.total, solve_assignment_max(s, rows, cols).total + 1e-9);
      }
    }
  }
}

TEST(HungarianForcedTest, ForcingTheOptimalPairsChangesNothing) {
  std::mt19937 rng(11);
  for (int t = 0; t < 30; ++t) {
    const int rows = 2 + t % 5;
    const int cols = 2 + (t * 3) % 5;
    const std::vector<double> s = random_real(rng, rows, cols, 0.0, 1.0);
    const Assignment best = solve_assignment_max(s, rows, cols);
    std::vector<std::pair<int, int>> forced;
    for (int r = 0; r < rows; ++r) {
      if (best.row_to_col[static_cast<std::size_t>(r)] >= 0 && r % 2 == 0) {
        forced.emplace_back(r, best.row_to_col[static_cast<std::size_t>(r)]);
      }
    }
    const Assignment a = solve_assignment_max_with_forced(s, rows, cols, forced);
    EXPECT_NEAR(a.total, best.total, 1e-12);
  }
}

// ---------------------------------------------------------------------------------------------
// Preconditions.

TEST(HungarianTest, ScoresFinite) {
  EXPECT_TRUE(scores_finite({}));
  EXPECT_TRUE(scores_finite({0.0, -1e300, 1e300, std::numeric_limits<double>::denorm_min()}));
  EXPECT_FALSE(scores_finite({0.0, std::numeric_limits<double>::quiet_NaN()}));
  EXPECT_FALSE(scores_finite({std::numeric_limits<double>::infinity()}));
  EXPECT_FALSE(scores_finite({-std::numeric_limits<double>::infinity(), 1.0}));
}

#ifndef NDEBUG
using HungarianDeathTest = ::testing::Test;

TEST(HungarianDeathTest, NonFiniteScoresAssert) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_DEATH(solve_assignment_max({1, nan, 2, 3}, 2, 2), "finite");
  EXPECT_DEATH(solve_assignment_max({1, 2, -inf, 3}, 2, 2), "finite");
  EXPECT_DEATH(solve_assignment_max_with_forced({inf, 2, 3, 4}, 2, 2, {{1, 1}}), "finite");
}

TEST(HungarianDeathTest, WrongSizeAsserts) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  EXPECT_DEATH(solve_assignment_max({1, 2, 3}, 2, 2), "");
  EXPECT_DEATH(solve_assignment_max({1, 2, 3, 4}, -1, 2), "");
}

TEST(HungarianDeathTest, BadForcedPairsAssert) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  const std::vector<double> s = {1, 2, 3, 4, 5, 6};
  EXPECT_DEATH(solve_assignment_max_with_forced(s, 2, 3, {{2, 0}}), "forced row out of range");
  EXPECT_DEATH(solve_assignment_max_with_forced(s, 2, 3, {{0, 3}}), "forced column out of range");
  EXPECT_DEATH(solve_assignment_max_with_forced(s, 2, 3, {{0, 0}, {0, 1}}), "row forced twice");
  EXPECT_DEATH(solve_assignment_max_with_forced(s, 2, 3, {{0, 1}, {1, 1}}), "column forced twice");
}
#else
TEST(HungarianTest, NonFiniteScoresGiveAValidMatchingWithoutAssertions) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<double> s = {nan, 1, 2, 3, 4, 5};
  const Assignment a = solve_assignment_max(s, 3, 2);
  ASSERT_EQ(a.row_to_col.size(), 3u);
  ASSERT_EQ(a.col_to_row.size(), 2u);
  int matched = 0;
  for (const int c : a.row_to_col) matched += c >= 0 ? 1 : 0;
  EXPECT_EQ(matched, 2);
  EXPECT_FALSE(std::isfinite(a.total));
}

TEST(HungarianForcedTest, InvalidForcedPairsAreSkippedWithoutAssertions) {
  const std::vector<double> s = {1, 2, 3,
                                 4, 5, 6};
  // (5, 0) is out of range; (0, 1) reuses row 0 of the kept pair (0, 0).
  const Assignment a = solve_assignment_max_with_forced(s, 2, 3, {{5, 0}, {0, 0}, {0, 1}});
  expect_well_formed(a, s, 2, 3);
  EXPECT_EQ(a.row_to_col, (std::vector<int>{0, 2}));
  EXPECT_EQ(a.total, 7.0);
}
#endif

}  // namespace
}  // namespace chainshift
