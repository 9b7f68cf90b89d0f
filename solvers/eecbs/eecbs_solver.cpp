// Translates the command line into SearchSettings, runs CbsSearch, fills SolverResult.
#include "eecbs_solver.hpp"

#include <stdexcept>

#include "cbs_search.hpp"
#include "deadline.hpp"
#include "distance_table.hpp"

namespace eecbs {

void declare_flags(mapf::ArgParser& parser) {
  parser.add_double("suboptimality", 1.5, "suboptimality bound w >= 1 (1 = optimal CBS)");
  parser.add_string("heuristic", "wdg", "admissible high-level heuristic: wdg, cg or zero");
  parser.add_string("inadmissible", "global", "cost-to-go estimate for OPEN: global or zero");
  parser.add_int("prioritize-conflicts", 1, "classify conflicts by cardinality (0/1)");
  parser.add_int("bypass", 1, "adopt bypasses (0/1)");
  parser.add_int("target-reasoning", 1, "target conflicts with length constraints (0/1)");
  parser.add_int("corridor-reasoning", 1, "corridor conflicts with range constraints (0/1)");
  parser.add_int("rectangle-reasoning", 1, "rectangle conflicts with barriers (0/1)");
}

void check_flags(const mapf::ArgParser& parser) {
  if (!(parser.get_double("suboptimality") >= 1.0)) {
    throw mapf::UsageError("--suboptimality must be >= 1");
  }
  const std::string h = parser.get_string("heuristic");
  if (h != "wdg" && h != "cg" && h != "zero")
    throw mapf::UsageError("--heuristic must be wdg, cg or zero");
  const std::string ih = parser.get_string("inadmissible");
  if (ih != "global" && ih != "zero")
    throw mapf::UsageError("--inadmissible must be global or zero");
}

namespace {

SearchSettings settings_from(const mapf::ArgParser& parser, unsigned seed) {
  check_flags(parser);
  SearchSettings s;
  s.suboptimality = parser.get_double("suboptimality");
  const std::string h = parser.get_string("heuristic");
  s.heuristic = h == "wdg"  ? AdmissibleHeuristic::Wdg
                : h == "cg" ? AdmissibleHeuristic::Cardinal
                            : AdmissibleHeuristic::Zero;
  s.learned_cost_to_go = parser.get_string("inadmissible") == "global";
  s.prioritize_conflicts = parser.get_int("prioritize-conflicts") != 0;
  s.bypass = parser.get_int("bypass") != 0;
  s.target_reasoning = parser.get_int("target-reasoning") != 0;
  s.corridor_reasoning = parser.get_int("corridor-reasoning") != 0;
  s.rectangle_reasoning = parser.get_int("rectangle-reasoning") != 0;
  s.seed = seed;
  return s;
}

}  // namespace

mapf::SolverResult solve(const mapf::Instance& instance, const mapf::CommonOptions& options,
                         const mapf::ArgParser& parser) {
  const SearchSettings settings = settings_from(parser, options.seed);
  const mapf::Deadline deadline(options.time_limit);
  const mapf::Grid& grid = *instance.grid;
  const int n = instance.num_agents();

  std::vector<std::vector<int>> dist(n);
  for (int a = 0; a < n; ++a) dist[a] = mapf::bfs_distances(grid, instance.goals[a]);
  Problem problem;
  problem.grid = &grid;
  mapf::SolverResult result;
  for (int a = 0; a < n; ++a) {
    problem.agents.push_back({instance.starts[a], instance.goals[a], &dist[a]});
    problem.initial.emplace_back(grid.size());
    problem.initial.back().limit_length_max(options.makespan_limit);
    if (dist[a][instance.starts[a]] >= mapf::kInfinity) {
      result.status = mapf::Status::NoSolution;
      result.message = "agent " + std::to_string(a) + " cannot reach its goal";
      return result;
    }
  }
  CbsSearch search(problem, settings, deadline);
  SearchOutcome out = search.run();
  result.counters["high_level_expanded"] = out.hl_expanded;
  result.counters["high_level_generated"] = out.hl_generated;
  result.counters["low_level_expanded"] = out.ll_expanded;
  result.counters["low_level_searches"] = out.ll_searches;
  result.counters["pair_searches"] = out.pair_searches;
  result.lower_bound = out.lower_bound;
  switch (out.outcome) {
    case Outcome::Solved:
      result.status = mapf::Status::Solved;
      result.paths = std::move(out.paths);
      break;
    case Outcome::Timeout:
    case Outcome::NodeLimit:
      result.status = mapf::Status::Timeout;
      result.message = "CPU time limit reached";
      break;
    case Outcome::NoSolution:
      result.status = mapf::Status::NoSolution;
      result.message = "the constraint tree is exhausted";
      break;
  }
  return result;
}

}  // namespace eecbs
