// Problem, SearchSettings and SearchOutcome: what one CBS/EECBS search gets and returns.
#pragma once

#include <vector>

#include "constraint_table.hpp"
#include "grid.hpp"
#include "paths.hpp"
#include "space_time_astar.hpp"

namespace eecbs {

// The agents of one search (the whole instance, or a pair inside the WDG heuristic),
// each with the constraints it starts under.
struct Problem {
  const mapf::Grid* grid = nullptr;
  std::vector<mapf::AgentQuery> agents;
  std::vector<mapf::ConstraintTable> initial;
  int num_agents() const { return static_cast<int>(agents.size()); }
};

enum class AdmissibleHeuristic { Zero, Cardinal, Wdg };

struct SearchSettings {
  double suboptimality = 1.5;
  AdmissibleHeuristic heuristic = AdmissibleHeuristic::Wdg;
  bool learned_cost_to_go = true;  // EES OPEN ordered by f^ with online-learned errors
  bool prioritize_conflicts = true;
  bool bypass = true;
  bool target_reasoning = true;
  bool corridor_reasoning = true;
  bool rectangle_reasoning = true;
  long node_limit = -1;  // stop after this many expansions (-1: none)
  unsigned seed = 0;
};

enum class Outcome { Solved, Timeout, NoSolution, NodeLimit };

struct SearchOutcome {
  Outcome outcome = Outcome::NoSolution;
  mapf::Paths paths;
  int cost = -1;
  int lower_bound = 0;  // proven lower bound on the optimal sum of costs
  int root_cost = 0;    // sum of the root's path costs (individually optimal if w = 1)
  std::vector<int> root_lengths;
  long hl_expanded = 0;
  long hl_generated = 0;
  long ll_expanded = 0;
  long ll_searches = 0;
  long pair_searches = 0;
};

}  // namespace eecbs
