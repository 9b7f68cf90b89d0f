// SearchContext: the state one search shares with its helpers (paths, tables, low level).
#pragma once

#include <vector>

#include "conflict_avoidance_table.hpp"
#include "constraint.hpp"
#include "deadline.hpp"
#include "hl_node.hpp"
#include "problem.hpp"
#include "space_time_astar.hpp"

namespace eecbs {

// Holds the paths and per-agent lower bounds of the node being worked on, builds each
// agent's constraint table from a node's branch, and runs the low-level search.
class SearchContext {
 public:
  SearchContext(const Problem& problem, const SearchSettings& settings,
                const mapf::Deadline& deadline);

  const Problem& problem() const { return *problem_; }
  const SearchSettings& settings() const { return *settings_; }
  const mapf::Deadline& deadline() const { return *deadline_; }
  const mapf::Grid& grid() const { return *problem_->grid; }
  int num_agents() const { return problem_->num_agents(); }

  // Points paths()/lower_bounds() at the node's view (its own paths, else its ancestors').
  void load(const HLNode& node);
  const mapf::Path& path(int agent) const { return *paths_[agent]; }
  int lower_bound(int agent) const { return lower_bounds_[agent]; }
  bool has_path(int agent) const { return paths_[agent] != nullptr; }
  void set_path(int agent, const mapf::Path* path, int lower_bound);
  std::vector<const mapf::Path*> path_pointers() const { return paths_; }
  std::vector<int> lower_bounds() const { return lower_bounds_; }
  void restore(const std::vector<const mapf::Path*>& paths, const std::vector<int>& lbs);

  // The agent's initial constraints plus every constraint on the node's branch.
  mapf::ConstraintTable table_for(const HLNode& node, int agent) const;
  // The branch's constraints that affect any of `agents`, canonically ordered.
  ConstraintKey key_for(const HLNode& node, std::initializer_list<int> agents) const;

  // Plans `agent` under `node`'s constraints, avoiding the other loaded paths.
  mapf::PathResult plan(const HLNode& node, int agent, int lower_bound, double w);
  // Earliest arrival of a search at `end` under `table`, below `upper_bound`.
  int travel_time(const mapf::ConstraintTable& table, int start, int end, int upper_bound) {
    return astar_.travel_time(start, end, table, upper_bound);
  }
  // Optimal cost of `agent` under `table` (kForever if none; -1 on timeout).
  int optimal_cost(const mapf::ConstraintTable& table, int agent);

  long ll_expanded = 0;
  long ll_searches = 0;
  bool timed_out = false;

 private:
  const Problem* problem_;
  const SearchSettings* settings_;
  const mapf::Deadline* deadline_;
  std::vector<const mapf::Path*> paths_;
  std::vector<int> lower_bounds_;
  mapf::SpaceTimeAStar astar_;
  mapf::ConflictAvoidanceTable avoid_;
};

}  // namespace eecbs
