// Validator: start, move, obstacle, vertex and swap checks over the padded timeline.
#include "validator.hpp"

#include <algorithm>

namespace mapf {

namespace {

int cell_at(const Path& path, std::size_t t) { return t < path.size() ? path[t] : path.back(); }

std::string where(const Grid& grid, int cell) {
  return "(" + std::to_string(grid.x(cell)) + "," + std::to_string(grid.y(cell)) + ")";
}

Validation fail(const std::string& reason) { return Validation{false, reason}; }

Validation check_single(const Instance& instance, const Path& path, int agent, bool require_goals) {
  const Grid& grid = *instance.grid;
  const std::string who = "agent " + std::to_string(agent);
  if (path.empty()) return fail(who + ": empty path");
  if (path.front() != instance.starts[agent])
    return fail(who + ": path does not begin at its start");
  for (std::size_t t = 0; t < path.size(); ++t) {
    if (!grid.is_free(path[t])) {
      return fail(who + ": blocked or out-of-map cell at t=" + std::to_string(t));
    }
    if (t > 0 && !grid.adjacent_or_same(path[t - 1], path[t])) {
      return fail(who + ": jump from " + where(grid, path[t - 1]) + " to " + where(grid, path[t]) +
                  " at t=" + std::to_string(t));
    }
  }
  if (require_goals && path.back() != instance.goals[agent]) {
    return fail(who + ": path ends at " + where(grid, path.back()) + ", not at its goal " +
                where(grid, instance.goals[agent]));
  }
  return Validation{};
}

// Checks timestep t for vertex conflicts (owner = agent at each cell at t) and swaps
// with t-1 (previous_owner = agent at each cell at t-1).
Validation check_step(const Instance& instance, const Paths& paths, std::size_t t,
                      std::vector<int>& owner, const std::vector<int>& previous_owner) {
  const int n = instance.num_agents();
  for (int i = 0; i < n; ++i) {
    const int cell = cell_at(paths[i], t);
    if (owner[cell] >= 0) {
      return fail("vertex conflict between agents " + std::to_string(owner[cell]) + " and " +
                  std::to_string(i) + " at " + where(*instance.grid, cell) +
                  " at t=" + std::to_string(t));
    }
    owner[cell] = i;
  }
  if (t == 0) return Validation{};
  for (int i = 0; i < n; ++i) {
    const int from = cell_at(paths[i], t - 1);
    const int to = cell_at(paths[i], t);
    if (from == to) continue;
    const int j = previous_owner[to];
    if (j >= 0 && j != i && cell_at(paths[j], t) == from) {
      return fail("swap conflict between agents " + std::to_string(i) + " and " +
                  std::to_string(j) + " between t=" + std::to_string(t - 1) +
                  " and t=" + std::to_string(t));
    }
  }
  return Validation{};
}

}  // namespace

Validation validate(const Instance& instance, const Paths& paths, bool require_goals) {
  const int n = instance.num_agents();
  if (static_cast<int>(paths.size()) != n) {
    return fail("expected " + std::to_string(n) + " paths, got " + std::to_string(paths.size()));
  }
  std::size_t horizon = 0;
  for (int i = 0; i < n; ++i) {
    const Validation single = check_single(instance, paths[i], i, require_goals);
    if (!single.ok) return single;
    horizon = std::max(horizon, paths[i].size());
  }
  std::vector<int> owner(instance.grid->size(), -1);
  std::vector<int> previous_owner(instance.grid->size(), -1);
  for (std::size_t t = 0; t < horizon; ++t) {
    const Validation step = check_step(instance, paths, t, owner, previous_owner);
    if (!step.ok) return step;
    if (t > 0) {
      for (int i = 0; i < n; ++i) previous_owner[cell_at(paths[i], t - 1)] = -1;
    }
    std::swap(owner, previous_owner);
  }
  return Validation{};
}

}  // namespace mapf
