// The lacam3 binary's two halves for run_solver: its flags and its solve function.
#pragma once

#include "instance.hpp"
#include "options.hpp"
#include "planner_options.hpp"
#include "result.hpp"

namespace lacam3 {

void declare_flags(mapf::ArgParser& parser);

// The planner's settings; throws mapf::UsageError on out-of-range values.
PlannerOptions planner_options(const mapf::CommonOptions& common, const mapf::ArgParser& parser);

mapf::SolverResult solve(const mapf::Instance& instance, const mapf::CommonOptions& common,
                         const mapf::ArgParser& parser);

}  // namespace lacam3
