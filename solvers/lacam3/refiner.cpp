// Refiner: group-wise replanning with LossAStar over a collision table.
#include "refiner.hpp"

#include <algorithm>
#include <numeric>
#include <random>

#include "collision_table.hpp"
#include "config_cost.hpp"
#include "loss_astar.hpp"

namespace lacam3 {

namespace {

// Per agent the prefix of its timeline up to its last arrival at the goal.
mapf::Paths trimmed_paths(const mapf::Instance& instance,
                          const std::vector<mapf::Config>& solution) {
  mapf::Paths paths = mapf::paths_from_configs(solution, instance.num_agents());
  for (int i = 0; i < instance.num_agents(); ++i) {
    const int arrival = mapf::arrival_time(paths[i], instance.goals[i]);
    if (arrival >= 0) paths[i].resize(arrival + 1);
  }
  return paths;
}

std::vector<mapf::Config> configs_from_paths(const mapf::Paths& paths) {
  std::size_t length = 0;
  for (const mapf::Path& path : paths) length = std::max(length, path.size());
  std::vector<mapf::Config> configs(length, mapf::Config(paths.size()));
  for (std::size_t i = 0; i < paths.size(); ++i) {
    for (std::size_t t = 0; t < length; ++t) {
      configs[t][i] = paths[i][std::min(t, paths[i].size() - 1)];
    }
  }
  return configs;
}

// Replans `group` in order; keeps the new paths when all succeed without more loss.
void refine_group(const mapf::Instance& instance, const mapf::DistanceTable& distances,
                  const std::vector<int>& group, mapf::Paths& paths, CollisionTable& table,
                  const std::function<bool()>& stop) {
  int old_loss = 0;
  for (int agent : group) {
    old_loss += path_loss(paths[agent]);
    table.remove(agent, paths[agent]);
  }
  int new_loss = 0;
  mapf::Paths fresh;
  for (int agent : group) {
    mapf::Path path =
        plan_loss_path(*instance.grid, distances, table, agent, instance.starts[agent],
                       instance.goals[agent], old_loss - new_loss - 1, stop);
    if (path.empty()) break;
    new_loss += path_loss(path);
    table.enroll(agent, path);
    fresh.push_back(std::move(path));
  }
  const bool better = fresh.size() == group.size() && new_loss <= old_loss;
  for (std::size_t k = 0; k < fresh.size(); ++k) {
    if (!better) table.remove(group[k], fresh[k]);
  }
  for (std::size_t k = 0; k < group.size(); ++k) {
    if (better) {
      paths[group[k]] = std::move(fresh[k]);
    } else {
      table.enroll(group[k], paths[group[k]]);
    }
  }
}

}  // namespace

std::vector<mapf::Config> refine(const mapf::Instance& instance,
                                 const mapf::DistanceTable& distances,
                                 const std::vector<mapf::Config>& solution, unsigned seed,
                                 const std::function<bool()>& stop) {
  if (solution.empty()) return {};
  const int n = instance.num_agents();
  std::mt19937 rng(seed);
  mapf::Paths paths = trimmed_paths(instance, solution);
  CollisionTable table(instance.grid->size());
  for (int i = 0; i < n; ++i) table.enroll(i, paths[i]);
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::shuffle(order.begin(), order.end(), rng);
  const int group_size =
      std::max(1, std::min(std::uniform_int_distribution<int>(1, 30)(rng), n / 4));
  for (int first = 0; first < n; first += group_size) {
    if (stop()) return {};
    const int last = std::min(n, first + group_size);
    const std::vector<int> group(order.begin() + first, order.begin() + last);
    refine_group(instance, distances, group, paths, table, stop);
  }
  return configs_from_paths(paths);
}

}  // namespace lacam3
