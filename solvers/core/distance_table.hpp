// DistanceTable: BFS distances from every cell to each agent's goal, computed lazily.
#pragma once

#include <vector>

#include "grid.hpp"
#include "instance.hpp"

namespace mapf {

// Distance used for unreachable cells (large, but safe to add small numbers to).
inline constexpr int kInfinity = 1 << 30;

// BFS (4-connected, unit cost) distances from `source` to every cell; kInfinity where
// unreachable or blocked.
std::vector<int> bfs_distances(const Grid& grid, int source);

// Per-agent distance-to-goal tables. An agent's table is built by one full BFS on its
// first get(); not thread-safe until precompute_all() has been called.
class DistanceTable {
 public:
  static constexpr int kInfinity = mapf::kInfinity;

  explicit DistanceTable(const Instance& instance);

  // Shortest-path distance from `cell` to agent `agent`'s goal (kInfinity if none).
  int get(int agent, int cell) const;
  // Builds every agent's table now (e.g. before sharing between threads).
  void precompute_all() const;

 private:
  const std::vector<int>& table(int agent) const;

  const Instance* instance_;
  mutable std::vector<std::vector<int>> tables_;
};

}  // namespace mapf
