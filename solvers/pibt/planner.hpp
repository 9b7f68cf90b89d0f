// PIBT planner: one-step Priority Inheritance with Backtracking, repeated until all
// agents stand on their goals together or a step or CPU limit is reached.
#pragma once

#include <cstdint>
#include <random>
#include <vector>

#include "deadline.hpp"
#include "distance_table.hpp"
#include "instance.hpp"
#include "paths.hpp"
#include "result.hpp"

namespace mapf::pibt {

class Planner {
 public:
  // `seed` drives every random tie-break, so a seed fixes the whole run.
  Planner(const Instance& instance, unsigned seed);

  // Plans up to `makespan_limit` steps. Status: solved (all at goals at the same
  // timestep), makespan_limit or timeout (both with the partial paths so far), or
  // no_solution when some goal is unreachable from its start.
  SolverResult run(int makespan_limit, const Deadline& deadline);

 private:
  struct Agent {
    int now = -1;
    int next = -1;             // -1 while undecided in the current step
    int elapsed = 0;           // steps since the agent was last at its goal
    int initial_distance = 0;  // tie-break: farther agents first
    std::uint32_t tie_breaker = 0;
  };

  bool has_higher_priority(int a, int b) const;
  void decide_next_configuration();
  // Tries to move `agent` to its best free candidate, pushing undecided occupants
  // (priority inheritance). `parent` (or -1) is the agent that pushed it, whose cell is
  // excluded to avoid swaps. On failure the agent stays and false is returned.
  bool push(int agent, int parent);
  // Candidate cells (neighbours and the current cell) in preference order; returns count.
  int ordered_candidates(int agent, int (&cells)[5]);
  // Moves every agent to its decided cell; returns true when all are at their goals.
  bool apply_next_configuration();
  Config current_configuration() const;
  SolverResult finish(Status status, const std::string& message,
                      const std::vector<Config>& configs) const;

  const Instance& instance_;
  DistanceTable distances_;
  std::mt19937 rng_;
  std::vector<Agent> agents_;
  std::vector<int> order_;
  std::vector<int> occupied_now_;
  std::vector<int> occupied_next_;
  long steps_ = 0;
};

}  // namespace mapf::pibt
