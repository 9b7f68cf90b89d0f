// eecbs: the CBS / EECBS solver binary (solver contract in solvers/README.md).
#include <iostream>

#include "eecbs_solver.hpp"
#include "solver_main.hpp"

int main(int argc, char** argv) {
  // run_solver reports exceptions from solve() as status "error"; bad flag values must
  // instead exit with code 2 and no output, so they are checked here first.
  try {
    mapf::ArgParser parser("eecbs");
    eecbs::declare_flags(parser);
    // run_solver's own flag, declared here too so this first parse accepts it.
    parser.add_string("path-format", "xy", "paths in the output: xy or moves");
    parser.parse(argc, argv);
    if (!parser.help_requested()) eecbs::check_flags(parser);
  } catch (const mapf::UsageError& e) {
    std::cerr << "eecbs: " << e.what() << "\n";
    return 2;
  }
  return mapf::run_solver(argc, argv, "eecbs", eecbs::declare_flags, eecbs::solve);
}
