// run_solver: the whole main() of a contract-following solver binary.
#pragma once

#include <functional>
#include <string>

#include "instance.hpp"
#include "options.hpp"
#include "result.hpp"

namespace mapf {

using FlagDeclarer = std::function<void(ArgParser&)>;
using SolveFunction =
    std::function<SolverResult(const Instance&, const CommonOptions&, const ArgParser&)>;
// Checks a solver's own flag values after parsing; throws UsageError for a bad one.
using FlagChecker = std::function<void(const CommonOptions&, const ArgParser&)>;

// Parses the command line and runs `check_flags` on it (bad input: stderr + return 2,
// no output file), loads map and scenario (any
// failure, including too many agents: stderr + return 2), runs `solve` (an escaping
// std::exception becomes status error), validates returned paths (a solved result must
// reach all goals; invalid paths become status error with the reason), fills cpu_seconds
// if the solver left it unset, and writes the output JSON with paths in the form
// --path-format asks for (xy or moves; return 0; 2 if unwritable).
// Use as: int main(int argc, char** argv) { return mapf::run_solver(argc, argv, ...); }
int run_solver(int argc, char** argv, const std::string& name, const FlagDeclarer& declare_flags,
               const SolveFunction& solve, const FlagChecker& check_flags = nullptr);

}  // namespace mapf
