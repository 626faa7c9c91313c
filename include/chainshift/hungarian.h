// Rectangular maximum-score assignment (Hungarian / Kuhn-Munkres, shortest augmenting paths with
// Jonker-Volgenant style potentials), used to match source chains to target chains.
#pragma once

#include <utility>
#include <vector>

namespace chainshift {

// One matching between rows and columns. -1 marks an unassigned row or column.
struct Assignment {
  std::vector<int> row_to_col;  // size rows; row_to_col[r] = column matched to row r, or -1
  std::vector<int> col_to_row;  // size cols; the inverse of row_to_col, or -1
  double total = 0;             // sum of score(r, row_to_col[r]) over the assigned rows
};

// True when every entry of score is finite (no NaN, no +/-Inf). Callers holding untrusted scores
// check this first: the solvers treat non-finite scores as a precondition violation.
bool scores_finite(const std::vector<double>& score);

// Maximum-total assignment of a rows x cols score matrix (row-major: score[r * cols + c]).
//
// Contract:
//  * Preconditions (asserted): rows >= 0, cols >= 0, score.size() == rows * cols, every score
//    finite. Scores should also be far from the double range limits (|score| well below 1e300)
//    so that differences of sums cannot overflow.
//  * The matching is always of size min(rows, cols): when rows <= cols every row gets a column,
//    when cols <= rows every column gets a row. Negative scores are still assigned; there is no
//    "leave it unmatched" option, so callers that want a threshold apply it to the result.
//  * rows == 0 or cols == 0 gives an empty matching with total 0 (the vectors still have sizes
//    rows and cols, filled with -1).
//  * Among the matchings of size min(rows, cols), the result has the maximum total (exactly for
//    integer-valued scores of moderate size; up to floating-point rounding otherwise).
//  * total is summed from the chosen scores in row order, not derived from the potentials.
//  * Runs in O(k^2 * K) time and O(K) extra space beyond a transposed copy, where
//    k = min(rows, cols) and K = max(rows, cols).
//
// Tie-breaking is deterministic (the result is a pure function of the input) and follows the
// search order: let the "short" side be the rows when rows <= cols and the columns otherwise.
// Short-side entries are inserted one at a time in ascending index order, and whenever several
// long-side candidates have exactly equal reduced cost the lowest index wins. Consequently, when
// all scores are equal, short-side entry i is matched to long-side entry i (row i -> column i for
// i < min(rows, cols)). "Equal" means bit-equal computed values; scores that differ only by
// rounding noise are not ties.
//
// In builds without assertions, non-finite scores yield a valid but unspecified matching of size
// min(rows, cols) (currently the diagonal) whose total is not finite; wrong sizes remain
// undefined behaviour.
Assignment solve_assignment_max(const std::vector<double>& score, int rows, int cols);

// As solve_assignment_max, but the given (row, col) pairs are fixed in the result and the
// remaining rows and columns are matched optimally among themselves (used to force the root
// chains to match each other). total includes the forced pairs' scores.
//
// Additional preconditions (asserted): every forced row is in [0, rows) and every forced column in
// [0, cols); no row and no column appears in more than one pair. In builds without assertions an
// offending pair is skipped (the earlier of two pairs sharing a row or column is kept), so the
// result is still a valid matching.
//
// The matching still has size min(rows, cols). Ties among the free rows and columns are broken as
// in solve_assignment_max applied to the submatrix of free rows and columns (both kept in
// ascending index order).
Assignment solve_assignment_max_with_forced(const std::vector<double>& score, int rows, int cols,
                                            const std::vector<std::pair<int, int>>& forced);

}  // namespace chainshift
