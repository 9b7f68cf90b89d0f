// lacam3: LaCAM* (engineered as in Okumura's lacam3) following the solver contract.
#include <exception>
#include <iostream>

#include "lacam3_solver.hpp"
#include "solver_main.hpp"

namespace {

// run_solver checks the syntax of flags; their ranges are checked here first, so a bad
// value also ends with exit code 2 and no output file.
bool flag_values_ok(int argc, char** argv) {
  mapf::ArgParser parser("lacam3");
  lacam3::declare_flags(parser);
  try {
    const mapf::CommonOptions common = parser.parse(argc, argv);
    if (!parser.help_requested()) lacam3::planner_options(common, parser);
  } catch (const mapf::UsageError& e) {
    std::cerr << "lacam3: " << e.what() << "\n" << parser.usage();
    return false;
  } catch (const std::exception&) {
    // Anything else is reported by run_solver's own parse.
  }
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  if (!flag_values_ok(argc, argv)) return 2;
  return mapf::run_solver(argc, argv, "lacam3", lacam3::declare_flags, lacam3::solve);
}
