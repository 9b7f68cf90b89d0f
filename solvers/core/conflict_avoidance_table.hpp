// ConflictAvoidanceTable: where other agents' paths are, so a search can prefer to avoid them.
#pragma once

#include <cstdint>
#include <vector>

#include "paths.hpp"

namespace mapf {

// Occupancy counts per (cell, timestep) of a set of paths, plus the timestep from which
// each path's agent parks at its last cell. Reusable: clear() forgets only touched cells.
class ConflictAvoidanceTable {
 public:
  explicit ConflictAvoidanceTable(int num_cells);

  void clear();
  void add_path(const Path& path);
  // Conflicts a move from `from` to `to` arriving at `t` has with the stored paths:
  // vertex conflicts, swaps, and arriving on a parked agent.
  int conflicts_for_step(int from, int to, int t) const;
  // Last timestep at which any stored path still moves.
  int last_timestep() const { return last_t_; }
  bool empty() const { return touched_.empty(); }

 private:
  int count(int cell, int t) const;

  std::vector<std::vector<uint16_t>> occupancy_;  // [cell][t]
  std::vector<int> parked_from_;                  // [cell]: earliest parking time
  std::vector<int> parked_count_;                 // [cell]: agents parked there
  std::vector<int> touched_;
  int last_t_ = 0;
};

}  // namespace mapf
