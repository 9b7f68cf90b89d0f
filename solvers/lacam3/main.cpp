// lacam3: LaCAM* (engineered as in Okumura's lacam3) following the solver contract.
#include "lacam3_solver.hpp"
#include "solver_main.hpp"

int main(int argc, char** argv) {
  // Flag ranges are checked with the parse, so a bad value ends with exit code 2 and no
  // output file.
  auto check = [](const mapf::CommonOptions& common, const mapf::ArgParser& parser) {
    lacam3::planner_options(common, parser);
  };
  return mapf::run_solver(argc, argv, "lacam3", lacam3::declare_flags, lacam3::solve, check);
}
