// SpaceTimeAStar: focal A* over (cell, timestep) for one agent under a ConstraintTable.
#pragma once

#include <cstdint>
#include <unordered_map>
#include <vector>

#include "conflict_avoidance_table.hpp"
#include "constraint_table.hpp"
#include "deadline.hpp"
#include "grid.hpp"
#include "paths.hpp"

namespace mapf {

// One agent's start, goal and distance-to-goal table (dist[cell]).
struct AgentQuery {
  int start = 0;
  int goal = 0;
  const std::vector<int>* dist = nullptr;
};

struct PathResult {
  Path path;            // empty when no path exists (or on timeout)
  int lower_bound = 0;  // proven lower bound on the optimal path cost
  long expanded = 0;
  bool timed_out = false;
};

// Focal search with suboptimality w: among open nodes with f <= w * min f, expands the
// one with fewest conflicts with the avoidance table (then smaller f, then smaller h).
// w = 1 gives an optimal path that breaks ties towards fewer conflicts.
class SpaceTimeAStar {
 public:
  explicit SpaceTimeAStar(const Grid& grid) : grid_(&grid) {}

  PathResult find_path(const AgentQuery& agent, const ConstraintTable& constraints,
                       const ConflictAvoidanceTable* avoid, int lower_bound, double w,
                       const Deadline* deadline, uint32_t tie_seed = 0);

  // Earliest timestep at which the agent can be at `end` (it need not stay), searching
  // only below `upper_bound`; kForever when none.
  int travel_time(int start, int end, const ConstraintTable& constraints, int upper_bound);

 private:
  struct Node {
    int cell, t, g, h, conflicts, parent;
    bool wait_at_goal, open;
    uint32_t stamp, tie;
    int f() const { return g + h; }
  };
  struct FocalEntry {
    int conflicts, f, h;
    uint32_t tie;
    int index;
    uint32_t stamp;
  };
  struct FocalWorse {
    bool operator()(const FocalEntry& a, const FocalEntry& b) const;
  };
  struct BucketEntry {
    int index;
    uint32_t stamp;
  };

  void reset();
  long long key(int cell, int t, bool wait_at_goal) const;
  void open_node(int index);
  void add_to_focal(int index);
  void raise_min_f(double w);
  Path extract_path(int index) const;

  const Grid* grid_;
  std::vector<Node> nodes_;
  std::unordered_map<long long, int> index_of_;
  std::vector<FocalEntry> focal_;                  // heap ordered by FocalWorse
  std::vector<std::vector<BucketEntry>> buckets_;  // open nodes by f
  std::vector<int> open_count_;                    // open nodes per f
  int open_total_ = 0;
  int min_f_ = 0;
  double focal_bound_ = 0;
};

}  // namespace mapf
