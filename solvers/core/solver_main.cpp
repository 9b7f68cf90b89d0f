// run_solver: parse, load, solve, self-validate, write; maps failures to exit codes.
#include "solver_main.hpp"

#include <iostream>
#include <new>
#include <optional>

#include "deadline.hpp"
#include "movingai.hpp"
#include "output.hpp"
#include "validator.hpp"

namespace mapf {

namespace {

constexpr int kExitOk = 0;
constexpr int kExitUsage = 2;

SolverResult error_result(const std::string& message) {
  SolverResult result;
  result.status = Status::Error;
  result.message = message;
  return result;
}

SolverResult solve_guarded(const SolveFunction& solve, const Instance& instance,
                           const CommonOptions& options, const ArgParser& parser) {
  const double start = process_cpu_seconds();
  SolverResult result;
  try {
    result = solve(instance, options, parser);
  } catch (const std::bad_alloc&) {
    result = error_result("out of memory");
  } catch (const std::exception& e) {
    result = error_result(std::string("solver failed: ") + e.what());
  }
  if (result.cpu_seconds < 0.0) result.cpu_seconds = process_cpu_seconds() - start;
  return result;
}

// Which paths a result passes on: solved paths must be complete; partial paths
// (makespan limit) must still be conflict-free. An invalid answer is reported as an
// error, never passed on. Other statuses carry no paths (the contract reads none):
// checking and writing a timed-out run's partial plan would spend CPU past the time
// limit (seconds for long plans).
void check_and_trim_paths(const Instance& instance, SolverResult& result) {
  const bool solved = result.status == Status::Solved;
  if (!solved && result.status != Status::MakespanLimit) {
    result.paths.clear();
    return;
  }
  const Validation check = validate(instance, result.paths, solved);
  if (check.ok) return;
  result.message = "invalid " + status_name(result.status) + " result: " + check.reason;
  result.status = Status::Error;
  result.paths.clear();
  result.first_solution_cpu_seconds.reset();
}

}  // namespace

int run_solver(int argc, char** argv, const std::string& name, const FlagDeclarer& declare_flags,
               const SolveFunction& solve, const FlagChecker& check_flags) {
  ArgParser parser(name);
  parser.add_string("path-format", "xy",
                    "paths in the output: xy (readable [x, y] lists) or moves (compact)");
  CommonOptions options;
  PathFormat path_format = PathFormat::Xy;
  try {
    if (declare_flags) declare_flags(parser);
    options = parser.parse(argc, argv);
    if (!parser.help_requested()) {
      path_format = parse_path_format(parser.get_string("path-format"));
      if (check_flags) check_flags(options, parser);
    }
  } catch (const std::exception& e) {
    std::cerr << name << ": " << e.what() << "\n" << parser.usage();
    return kExitUsage;
  }
  if (parser.help_requested()) {
    std::cout << parser.usage();
    return kExitOk;
  }
  std::optional<Grid> grid;
  Instance instance;
  try {
    grid.emplace(load_map(options.map));
    instance = load_scen(*grid, options.scen, options.agents);
  } catch (const std::exception& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return kExitUsage;
  }
  SolverResult result = solve_guarded(solve, instance, options, parser);
  check_and_trim_paths(instance, result);
  try {
    write_result(options.output, name, instance, result, path_format);
  } catch (const std::exception& e) {
    std::cerr << name << ": " << e.what() << "\n";
    return kExitUsage;
  }
  return kExitOk;
}

}  // namespace mapf
