// Paths: per-agent sequences of cell ids and the cost measures computed from them.
#pragma once

#include <vector>

#include "instance.hpp"

namespace mapf {

// Cell ids from timestep 0; the agent stays at the last cell after the path ends.
using Path = std::vector<int>;
using Paths = std::vector<Path>;
// One cell id per agent at a timestep.
using Config = std::vector<int>;

// Timestep at which the path last arrives at `goal` and stays there (trailing waits
// excluded); -1 when the path is empty or does not end at `goal`.
int arrival_time(const Path& path, int goal);

// Sum over agents of arrival_time; an agent not ending at its goal counts its path's
// last timestep (size - 1). Meaningful as SoC only when every agent ends at its goal.
int sum_of_costs(const Paths& paths, const Instance& instance);

// Largest per-agent cost as in sum_of_costs.
int makespan(const Paths& paths, const Instance& instance);

// Number of agents whose path ends at their goal.
int agents_at_goal(const Paths& paths, const Instance& instance);

// Turns a sequence of configurations (configs[t][agent]) into one path per agent.
Paths paths_from_configs(const std::vector<Config>& configs, int num_agents);

}  // namespace mapf
