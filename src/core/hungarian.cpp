#include "chainshift/hungarian.h"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <limits>

namespace chainshift {

namespace {

// Minimum-cost matching of every one of n rows into m >= n columns; cost(i, j) is read from a
// row-major n x m matrix. Returns row_to_col (size n). This is the classic shortest augmenting
// path formulation: rows are added one by one and a Dijkstra-like search over reduced costs
// (cost - u[row] - v[col]) finds the cheapest way to make room for the new row. Indices inside are
// 1-based so that column 0 can serve as the virtual source holding the row being inserted.
std::vector<int> solve_min_rows_into_cols(const std::vector<double>& cost, std::size_t n,
                                          std::size_t m) {
  assert(n <= m);
  const double kInf = std::numeric_limits<double>::infinity();
  const std::size_t kNone = std::numeric_limits<std::size_t>::max();

  std::vector<double> u(n + 1, 0.0);       // row potentials
  std::vector<double> v(m + 1, 0.0);       // column potentials
  std::vector<std::size_t> p(m + 1, 0);    // p[j] = row holding column j, 0 = free
  std::vector<std::size_t> way(m + 1, 0);  // predecessor column on the shortest path
  std::vector<double> minv(m + 1);
  std::vector<char> used(m + 1);

  for (std::size_t i = 1; i <= n; ++i) {
    p[0] = i;
    std::size_t j0 = 0;
    std::fill(minv.begin(), minv.end(), kInf);
    std::fill(used.begin(), used.end(), 0);
    do {
      used[j0] = 1;
      const std::size_t i0 = p[j0];
      const double* cost_row = cost.data() + (i0 - 1) * m;
      double delta = kInf;
      std::size_t j1 = kNone;
      for (std::size_t j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = cost_row[j - 1] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        // Strict < keeps the lowest column index among equal candidates: the documented
        // tie-break.
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      if (j1 == kNone) {
        // Only reachable when reduced costs are NaN (non-finite input or overflow). Taking the
        // first unused column keeps the search finite and the matching well formed.
        for (std::size_t j = 1; j <= m; ++j) {
          if (!used[j]) {
            j1 = j;
            break;
          }
        }
        assert(j1 != kNone);
        way[j1] = j0;
        delta = 0;
      }
      for (std::size_t j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    // Flip the alternating path back to the source.
    do {
      const std::size_t j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }

  std::vector<int> row_to_col(n, -1);
  for (std::size_t j = 1; j <= m; ++j) {
    if (p[j] != 0) row_to_col[p[j] - 1] = static_cast<int>(j - 1);
  }
  return row_to_col;
}

Assignment empty_assignment(int rows, int cols) {
  Assignment a;
  a.row_to_col.assign(static_cast<std::size_t>(rows), -1);
  a.col_to_row.assign(static_cast<std::size_t>(cols), -1);
  return a;
}

void fill_inverse_and_total(Assignment& a, const std::vector<double>& score, int cols) {
  a.total = 0;
  for (std::size_t r = 0; r < a.row_to_col.size(); ++r) {
    const int c = a.row_to_col[r];
    if (c < 0) continue;
    a.col_to_row[static_cast<std::size_t>(c)] = static_cast<int>(r);
    a.total += score[r * static_cast<std::size_t>(cols) + static_cast<std::size_t>(c)];
  }
}

}  // namespace

bool scores_finite(const std::vector<double>& score) {
  for (const double s : score) {
    if (!std::isfinite(s)) return false;
  }
  return true;
}

Assignment solve_assignment_max(const std::vector<double>& score, int rows, int cols) {
  assert(rows >= 0 && cols >= 0);
  assert(score.size() == static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  const bool finite = scores_finite(score);
  assert(finite && "solve_assignment_max: scores must be finite");

  Assignment a = empty_assignment(rows, cols);
  if (rows == 0 || cols == 0) return a;

  if (!finite) {
    // Release-build fallback for a violated precondition: a valid matching, no search.
    for (int k = 0; k < std::min(rows, cols); ++k) a.row_to_col[static_cast<std::size_t>(k)] = k;
    fill_inverse_and_total(a, score, cols);
    return a;
  }

  // Maximising score is minimising its negation. The solver wants the short side as its rows, so
  // a tall matrix is transposed.
  const auto ur = static_cast<std::size_t>(rows);
  const auto uc = static_cast<std::size_t>(cols);
  std::vector<double> cost(score.size());
  if (ur <= uc) {
    for (std::size_t k = 0; k < score.size(); ++k) cost[k] = -score[k];
    a.row_to_col = solve_min_rows_into_cols(cost, ur, uc);
  } else {
    for (std::size_t r = 0; r < ur; ++r) {
      for (std::size_t c = 0; c < uc; ++c) cost[c * ur + r] = -score[r * uc + c];
    }
    const std::vector<int> col_to_row = solve_min_rows_into_cols(cost, uc, ur);
    for (std::size_t c = 0; c < uc; ++c) {
      a.row_to_col[static_cast<std::size_t>(col_to_row[c])] = static_cast<int>(c);
    }
  }
  fill_inverse_and_total(a, score, cols);
  return a;
}

Assignment solve_assignment_max_with_forced(const std::vector<double>& score, int rows, int cols,
                                            const std::vector<std::pair<int, int>>& forced) {
  assert(rows >= 0 && cols >= 0);
  assert(score.size() == static_cast<std::size_t>(rows) * static_cast<std::size_t>(cols));
  assert(scores_finite(score) && "solve_assignment_max_with_forced: scores must be finite");

  Assignment a = empty_assignment(rows, cols);
  for (const auto& [r, c] : forced) {
    assert(r >= 0 && r < rows && "forced row out of range");
    assert(c >= 0 && c < cols && "forced column out of range");
    assert(a.row_to_col[static_cast<std::size_t>(r)] == -1 && "row forced twice");
    assert(a.col_to_row[static_cast<std::size_t>(c)] == -1 && "column forced twice");
    // Without assertions an invalid pair is skipped so the result stays a valid matching.
    if (r < 0 || r >= rows || c < 0 || c >= cols) continue;
    if (a.row_to_col[static_cast<std::size_t>(r)] != -1) continue;
    if (a.col_to_row[static_cast<std::size_t>(c)] != -1) continue;
    a.row_to_col[static_cast<std::size_t>(r)] = c;
    a.col_to_row[static_cast<std::size_t>(c)] = r;
  }

  // Solve the submatrix of free rows and columns, both kept in ascending order so the tie-break
  // of solve_assignment_max carries over.
  std::vector<int> free_rows;
  std::vector<int> free_cols;
  for (int r = 0; r < rows; ++r) {
    if (a.row_to_col[static_cast<std::size_t>(r)] == -1) free_rows.push_back(r);
  }
  for (int c = 0; c < cols; ++c) {
    if (a.col_to_row[static_cast<std::size_t>(c)] == -1) free_cols.push_back(c);
  }
  const int sub_rows = static_cast<int>(free_rows.size());
  const int sub_cols = static_cast<int>(free_cols.size());
  std::vector<double> sub(free_rows.size() * free_cols.size());
  for (std::size_t i = 0; i < free_rows.size(); ++i) {
    for (std::size_t j = 0; j < free_cols.size(); ++j) {
      sub[i * free_cols.size() + j] =
          score[static_cast<std::size_t>(free_rows[i]) * static_cast<std::size_t>(cols) +
                static_cast<std::size_t>(free_cols[j])];
    }
  }
  const Assignment rest = solve_assignment_max(sub, sub_rows, sub_cols);
  for (std::size_t i = 0; i < free_rows.size(); ++i) {
    const int j = rest.row_to_col[i];
    if (j >= 0) {
      a.row_to_col[static_cast<std::size_t>(free_rows[i])] = free_cols[static_cast<std::size_t>(j)];
    }
  }
  fill_inverse_and_total(a, score, cols);
  return a;
}

}  // namespace chainshift
