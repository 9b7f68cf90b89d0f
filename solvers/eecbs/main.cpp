// eecbs: the CBS / EECBS solver binary (solver contract in solvers/README.md).
#include "eecbs_solver.hpp"
#include "solver_main.hpp"

int main(int argc, char** argv) {
  // Bad flag values end with exit code 2 and no output (run_solver's flag check), not
  // with status "error" from inside solve().
  auto check = [](const mapf::CommonOptions&, const mapf::ArgParser& parser) {
    eecbs::check_flags(parser);
  };
  return mapf::run_solver(argc, argv, "eecbs", eecbs::declare_flags, eecbs::solve, check);
}
