// pibt: the contract-following command-line binary around the PIBT planner.
#include "planner.hpp"
#include "solver_main.hpp"

namespace {

mapf::SolverResult solve(const mapf::Instance& instance, const mapf::CommonOptions& options,
                         const mapf::ArgParser&) {
  const mapf::Deadline deadline(options.time_limit);
  mapf::pibt::Planner planner(instance, options.seed);
  mapf::SolverResult result = planner.run(options.makespan_limit, deadline);
  result.cpu_seconds = deadline.elapsed();
  return result;
}

}  // namespace

int main(int argc, char** argv) { return mapf::run_solver(argc, argv, "pibt", nullptr, solve); }
