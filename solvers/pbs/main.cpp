// pbs: the Priority-Based Search solver binary (contract in solvers/README.md).
#include "options.hpp"
#include "pbs_search.hpp"
#include "solver_main.hpp"

int main(int argc, char** argv) {
  auto declare = [](mapf::ArgParser&) {};
  auto solve = [](const mapf::Instance& instance, const mapf::CommonOptions& options,
                  const mapf::ArgParser&) {
    pbs::PbsSettings settings;
    settings.time_limit = options.time_limit;
    settings.makespan_limit = options.makespan_limit;
    settings.seed = options.seed;
    pbs::PbsSearch search(instance, settings);
    return search.solve();
  };
  return mapf::run_solver(argc, argv, "pbs", declare, solve);
}
