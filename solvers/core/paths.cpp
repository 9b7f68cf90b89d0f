// Paths: arrival times, sum of costs, makespan, agents at goal.
#include "paths.hpp"

#include <algorithm>

namespace mapf {

int arrival_time(const Path& path, int goal) {
  if (path.empty() || path.back() != goal) return -1;
  int t = static_cast<int>(path.size()) - 1;
  while (t > 0 && path[t - 1] == goal) --t;
  return t;
}

namespace {

int agent_cost(const Path& path, int goal) {
  const int arrival = arrival_time(path, goal);
  if (arrival >= 0) return arrival;
  return path.empty() ? 0 : static_cast<int>(path.size()) - 1;
}

}  // namespace

int sum_of_costs(const Paths& paths, const Instance& instance) {
  int total = 0;
  const int n = std::min(static_cast<int>(paths.size()), instance.num_agents());
  for (int i = 0; i < n; ++i) total += agent_cost(paths[i], instance.goals[i]);
  return total;
}

int makespan(const Paths& paths, const Instance& instance) {
  int longest = 0;
  const int n = std::min(static_cast<int>(paths.size()), instance.num_agents());
  for (int i = 0; i < n; ++i) longest = std::max(longest, agent_cost(paths[i], instance.goals[i]));
  return longest;
}

int agents_at_goal(const Paths& paths, const Instance& instance) {
  int count = 0;
  const int n = std::min(static_cast<int>(paths.size()), instance.num_agents());
  for (int i = 0; i < n; ++i) {
    if (!paths[i].empty() && paths[i].back() == instance.goals[i]) ++count;
  }
  return count;
}

Paths paths_from_configs(const std::vector<Config>& configs, int num_agents) {
  Paths paths(num_agents);
  for (Path& path : paths) path.reserve(configs.size());
  for (const Config& config : configs) {
    for (int i = 0; i < num_agents; ++i) paths[i].push_back(config[i]);
  }
  return paths;
}

}  // namespace mapf
