// The eecbs binary's flags and its solve function for run_solver.
#pragma once

#include "instance.hpp"
#include "options.hpp"
#include "result.hpp"

namespace eecbs {

void declare_flags(mapf::ArgParser& parser);
// Throws mapf::UsageError when a solver flag has a bad value.
void check_flags(const mapf::ArgParser& parser);
mapf::SolverResult solve(const mapf::Instance& instance, const mapf::CommonOptions& options,
                         const mapf::ArgParser& parser);

}  // namespace eecbs
