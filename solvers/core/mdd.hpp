// Mdd: the multi-valued decision diagram of all of one agent's paths of a given cost.
#pragma once

#include <vector>

#include "constraint_table.hpp"
#include "grid.hpp"

namespace mapf {

// levels[t] holds, sorted, every cell the agent can occupy at timestep t on some path of
// cost levels.size() - 1 that obeys the constraints (ending at the goal for good).
// Empty when no such path exists.
class Mdd {
 public:
  Mdd() = default;
  Mdd(const Grid& grid, const ConstraintTable& constraints, int start, int goal,
      const std::vector<int>& dist, int cost);

  bool empty() const { return levels_.empty(); }
  int cost() const { return static_cast<int>(levels_.size()) - 1; }
  int num_levels() const { return static_cast<int>(levels_.size()); }
  const std::vector<int>& level(int t) const { return levels_[t]; }
  bool contains(int t, int cell) const;
  // True when timestep t has exactly one cell and it is `cell`.
  bool singleton_at(int t, int cell) const;

 private:
  std::vector<std::vector<int>> levels_;
};

}  // namespace mapf
