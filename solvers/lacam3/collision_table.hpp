// CollisionTable: who is where at which timestep, for SUO and the refiners.
#pragma once

#include <vector>

#include "paths.hpp"

namespace lacam3 {

// Agents per (cell, timestep) of enrolled paths, plus where paths end (their agents stay
// there forever). Keeps a running count of pairwise collisions among enrolled paths.
class CollisionTable {
 public:
  explicit CollisionTable(int num_cells);

  // Collisions of a step from `from` (at t) to `to` (at t + 1) with enrolled paths:
  // vertex, swap, and stepping on a parked agent.
  int step_cost(int from, int to, int t) const;
  void enroll(int agent, const mapf::Path& path);
  void remove(int agent, const mapf::Path& path);
  // Last timestep at which any enrolled agent occupies `cell` (-1 when none).
  int last_visit(int cell) const;
  // True when some enrolled path ends at `cell` (it is blocked from then on).
  bool is_parking(int cell) const { return !parked_since_[cell].empty(); }
  // One past the last timestep with any entry.
  int horizon() const { return horizon_; }
  long collisions() const { return collisions_; }

 private:
  int count_at(int cell, int t) const;
  bool at(int agent, int cell, int t) const;
  void adjust_collisions(const mapf::Path& path, int sign);

  std::vector<std::vector<std::vector<int>>> agents_;  // [cell][t] -> agents
  std::vector<std::vector<int>> parked_since_;         // [cell] -> end timesteps
  int horizon_ = 0;
  long collisions_ = 0;
};

}  // namespace lacam3
