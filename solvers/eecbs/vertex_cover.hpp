// Minimum weighted vertex cover of a small dependency graph (the WDG heuristic's value).
#pragma once

#include <vector>

namespace eecbs {

// `weights` is a symmetric n x n matrix (row-major) of non-negative edge weights.
// Returns a lower bound on the minimum total vertex weight x with x_i + x_j >= w_ij:
// exact per connected component up to `exact_limit` vertices, a greedy weighted
// matching (still a lower bound) for larger components.
int weighted_vertex_cover(const std::vector<int>& weights, int n, int exact_limit = 5);

}  // namespace eecbs
