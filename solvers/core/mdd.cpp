// Mdd construction: forward reachability within the cost bound, then backward pruning.
#include "mdd.hpp"

#include <algorithm>

namespace mapf {

namespace {

bool move_allowed(const ConstraintTable& ct, int from, int to, int t, int goal, int cost) {
  if (ct.vertex_blocked(to, t) || ct.edge_blocked(from, to, t)) return false;
  // Waiting at the goal into the last level would mean the path really ended earlier.
  return !(t == cost && from == goal && to == goal);
}

}  // namespace

Mdd::Mdd(const Grid& grid, const ConstraintTable& ct, int start, int goal,
         const std::vector<int>& dist, int cost) {
  if (cost < 0 || cost < ct.holding_time(goal) || cost > ct.length_max()) return;
  if (ct.vertex_blocked(start, 0) || dist[start] > cost) return;
  std::vector<std::vector<int>> reach(cost + 1);
  std::vector<int> mark(grid.size(), -1);
  reach[0].push_back(start);
  for (int t = 0; t < cost; ++t) {
    for (int cell : reach[t]) {
      const auto& nbrs = grid.neighbors(cell);
      for (size_t k = 0; k <= nbrs.size(); ++k) {
        const int next = k < nbrs.size() ? nbrs[k] : cell;
        if (mark[next] == t + 1 || dist[next] > cost - (t + 1)) continue;
        if (!move_allowed(ct, cell, next, t + 1, goal, cost)) continue;
        mark[next] = t + 1;
        reach[t + 1].push_back(next);
      }
    }
    if (reach[t + 1].empty()) return;
  }
  // dist[next] <= 0 at the last level means next == goal.
  if (reach[cost].empty()) return;
  levels_.assign(cost + 1, {});
  levels_[cost] = {goal};
  for (int t = cost - 1; t >= 0; --t) {
    const auto& above = levels_[t + 1];
    for (int cell : reach[t]) {
      const auto& nbrs = grid.neighbors(cell);
      bool keep = false;
      for (size_t k = 0; k <= nbrs.size() && !keep; ++k) {
        const int next = k < nbrs.size() ? nbrs[k] : cell;
        keep = std::binary_search(above.begin(), above.end(), next) &&
               move_allowed(ct, cell, next, t + 1, goal, cost);
      }
      if (keep) levels_[t].push_back(cell);
    }
    std::sort(levels_[t].begin(), levels_[t].end());
    if (levels_[t].empty()) {
      levels_.clear();
      return;
    }
  }
}

bool Mdd::contains(int t, int cell) const {
  if (t < 0 || t >= num_levels()) return false;
  return std::binary_search(levels_[t].begin(), levels_[t].end(), cell);
}

bool Mdd::singleton_at(int t, int cell) const {
  return t >= 0 && t < num_levels() && levels_[t].size() == 1 && levels_[t][0] == cell;
}

}  // namespace mapf
