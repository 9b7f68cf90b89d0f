// SolverResult: what a solver returns; the writer derives soc, makespan and agents_at_goal.
#pragma once

#include <map>
#include <optional>
#include <string>

#include "paths.hpp"

namespace mapf {

enum class Status { Solved, Timeout, NoSolution, MakespanLimit, Error };

// The contract's spelling: "solved", "timeout", "no_solution", "makespan_limit", "error".
std::string status_name(Status status);

struct SolverResult {
  Status status = Status::Error;
  std::string message;
  // Negative means "not measured": run_solver then fills in the CPU time of solve().
  double cpu_seconds = -1.0;
  // Anytime solvers set it; when unset the writer uses cpu_seconds if solved, else null.
  std::optional<double> first_solution_cpu_seconds;
  std::optional<long> lower_bound;
  std::map<std::string, long> counters;
  // Required for Solved and MakespanLimit; may be partial for Timeout; else empty.
  Paths paths;
};

}  // namespace mapf
