// Sipp: safe-interval path planning for one agent against hard higher-priority paths,
// breaking ties between shortest paths by fewer collisions with soft paths.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "deadline.hpp"
#include "distance_table.hpp"
#include "grid.hpp"
#include "paths.hpp"
#include "reservation_table.hpp"

namespace pbs {

enum class PlanOutcome { Found, NoPath, Timeout };

// How the search weighs waiting. Reference: as J. Li's PBS, whose searches the paper's
// PBS results come from (a node dominates a later one at the same safe interval when it
// has no more collisions; a wait adds its length to f). Exact: waiting in a colliding run
// counts its collisions in the dominance test, and a wait costs only what it delays the
// arrival past the heuristic.
enum class SippRules { Reference, Exact };

struct PlanResult {
  PlanOutcome outcome = PlanOutcome::NoPath;
  mapf::Path path;  // start to goal, waits included, no trailing waits
};

// One planner per search, reused for every call. Usage: table() -> clear, add hard and
// soft paths, then plan(). The returned path is a shortest one (earliest arrival at the
// goal such that the goal is never hard-blocked afterwards) within `max_timestep`; among
// those it prefers few collisions with the soft paths.
class Sipp {
 public:
  Sipp(const mapf::Grid& grid, const mapf::DistanceTable& distances, const mapf::Deadline& deadline,
       unsigned seed, int max_timestep, SippRules rules);

  ReservationTable& table() { return table_; }
  PlanResult plan(int agent, int start, int goal);
  // Search nodes expanded over all calls so far.
  long expanded() const { return expanded_; }

 private:
  struct Node {
    int cell;
    int interval;  // index into table_.intervals(cell)
    int arrival;
    int f;
    int conflicts;  // collisions with soft paths so far
    int parent;     // index into nodes_, -1 for the start
    std::uint32_t tie;
    bool dead;  // dominated after being generated
  };
  // Min-heap order: f, then conflicts, then larger arrival (closer to goal), then tie.
  struct Worse {
    const std::vector<Node>* nodes;
    bool operator()(int a, int b) const;
  };

  void reset();
  void expand(int index, int agent);
  void generate_moves(int index, int agent, int next_cell);
  void generate_wait(int index, int agent);
  // Adds the node unless a kept node at its state is at least as good; drops kept nodes
  // it beats. Nodes at a state are a Pareto set over (arrival, conflicts).
  void offer(const Node& node);
  mapf::Path extract(int index) const;
  static int lingering(const SafeInterval& interval, int arrival, int next_arrival);

  const mapf::Grid* grid_;
  const mapf::DistanceTable* distances_;
  const mapf::Deadline* deadline_;
  int max_timestep_;
  SippRules rules_;
  ReservationTable table_;
  std::mt19937 rng_;
  long expanded_ = 0;

  std::vector<Node> nodes_;
  std::vector<int> open_;
  // kept_[cell][interval]: indices of the non-dominated nodes at that state.
  std::vector<std::vector<std::vector<int>>> kept_;
  std::vector<int> kept_cells_;
};

}  // namespace pbs
