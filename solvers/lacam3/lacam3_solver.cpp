// lacam3 solver: flags -> PlannerOptions, LaCAM* search -> contract result.
#include "lacam3_solver.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "deadline.hpp"
#include "distance_table.hpp"
#include "planner.hpp"

namespace lacam3 {

PlannerOptions planner_options(const mapf::CommonOptions& common, const mapf::ArgParser& parser) {
  PlannerOptions options;
  options.swap = !parser.get_flag("no-swap");
  options.pibt_runs = parser.get_int("pibt-runs");
  options.scatter = parser.get_flag("scatter");
  options.scatter_margin = parser.get_int("scatter-margin");
  options.improve_time = parser.get_flag("anytime") ? -1.0 : parser.get_double("improve-time");
  options.refiners = parser.get_int("refiners");
  options.threads = parser.get_int("threads");
  options.restart_probability = parser.get_double("restart-prob");
  options.jump_probability = parser.get_double("jump-prob");
  options.makespan_limit = common.makespan_limit;
  options.seed = common.seed;
  if (options.pibt_runs < 1) throw mapf::UsageError("--pibt-runs must be at least 1");
  if (options.threads < 1) throw mapf::UsageError("--threads must be at least 1");
  if (options.refiners < 0) throw mapf::UsageError("--refiners must be non-negative");
  if (options.scatter_margin < 0) throw mapf::UsageError("--scatter-margin must be non-negative");
  for (const auto& [flag, value] : {std::pair{"--restart-prob", options.restart_probability},
                                    std::pair{"--jump-prob", options.jump_probability}}) {
    if (!(value >= 0.0 && value <= 1.0)) {
      throw mapf::UsageError(std::string(flag) + " must be a probability in [0, 1]");
    }
  }
  if (options.improve_time < 0.0 && !parser.get_flag("anytime")) {
    throw mapf::UsageError("--improve-time must be non-negative (use --anytime)");
  }
  return options;
}

namespace {

// Agents whose goal lies outside their start's component: no solution can exist.
int unreachable_agent(const mapf::Instance& instance, const mapf::DistanceTable& distances) {
  for (int i = 0; i < instance.num_agents(); ++i) {
    if (distances.get(i, instance.starts[i]) >= mapf::kInfinity) return i;
  }
  return -1;
}

mapf::Paths truncated(const Plan& plan, int num_agents, int last_timestep) {
  const std::size_t length = std::min<std::size_t>(plan.size(), last_timestep + 1);
  return mapf::paths_from_configs(Plan(plan.begin(), plan.begin() + length), num_agents);
}

void fill_status(const SearchOutcome& outcome, const mapf::Instance& instance, int makespan_limit,
                 mapf::SolverResult& result) {
  const int n = instance.num_agents();
  if (!outcome.solution.empty()) {
    if (static_cast<int>(outcome.solution.size()) - 1 <= makespan_limit) {
      result.status = mapf::Status::Solved;
      result.paths = mapf::paths_from_configs(outcome.solution, n);
    } else {
      result.status = mapf::Status::MakespanLimit;
      result.message = "the solution found is longer than the makespan limit";
      result.paths = truncated(outcome.solution, n, makespan_limit);
    }
  } else if (outcome.exhausted && outcome.depth_pruned) {
    result.status = mapf::Status::MakespanLimit;
    result.message = "no solution within the makespan limit";
    result.paths = truncated(outcome.closest, n, makespan_limit);
  } else if (outcome.exhausted) {
    result.status = mapf::Status::NoSolution;
    result.message = "search space exhausted without reaching the goal configuration";
  } else {
    result.status = mapf::Status::Timeout;
    result.message = "time limit reached before a solution was found";
  }
}

}  // namespace

void declare_flags(mapf::ArgParser& parser) {
  parser.add_flag("no-swap", false, "PIBT without the swap operation");
  parser.add_int("pibt-runs", 1, "PIBT runs per expansion (Monte-Carlo configuration generator)");
  parser.add_flag("scatter", false, "space-utilisation optimisation (SUO) hints for PIBT");
  parser.add_int("scatter-margin", 10, "SUO: allowed detour over the shortest path length");
  parser.add_double("improve-time", 0.0,
                    "CPU seconds of LaCAM* improvement after the first solution (0: stop there)");
  parser.add_flag("anytime", false, "improve until the time limit (or proven optimal)");
  parser.add_int("refiners", 0, "refinement workers during improvement");
  parser.add_int("threads", 1, "threads (1: single-threaded and deterministic)");
  parser.add_double("restart-prob", 0.001, "probability of re-inserting the start node");
  parser.add_double("jump-prob", 0.01, "after a solution: probability of a random open node");
}

mapf::SolverResult solve(const mapf::Instance& instance, const mapf::CommonOptions& common,
                         const mapf::ArgParser& parser) {
  const mapf::Deadline deadline(common.time_limit);
  const PlannerOptions options = planner_options(common, parser);
  mapf::DistanceTable distances(instance);
  distances.precompute_all();
  mapf::SolverResult result;
  long sum_of_distances = 0;
  for (int i = 0; i < instance.num_agents(); ++i) {
    sum_of_distances += distances.get(i, instance.starts[i]);
  }
  const int stuck = unreachable_agent(instance, distances);
  if (stuck >= 0) {
    result.status = mapf::Status::NoSolution;
    result.message = "agent " + std::to_string(stuck) + " cannot reach its goal";
    result.cpu_seconds = deadline.elapsed();
    return result;
  }
  result.lower_bound = sum_of_distances;
  Planner planner(instance, distances, options, deadline);
  const SearchOutcome outcome = planner.solve();
  fill_status(outcome, instance, common.makespan_limit, result);
  result.counters = outcome.counters;
  if (outcome.first_solution_seconds >= 0.0) {
    result.first_solution_cpu_seconds = outcome.first_solution_seconds;
  }
  result.cpu_seconds = deadline.elapsed();
  return result;
}

}  // namespace lacam3
