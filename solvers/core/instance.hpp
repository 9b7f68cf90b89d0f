// Instance: a MAPF problem, a grid plus one start and one goal cell per agent.
#pragma once

#include <vector>

#include "grid.hpp"

namespace mapf {

// Start and goal cell ids per agent. The grid is owned elsewhere and must outlive this.
struct Instance {
  const Grid* grid = nullptr;
  std::vector<int> starts;
  std::vector<int> goals;

  int num_agents() const { return static_cast<int>(starts.size()); }
};

}  // namespace mapf
