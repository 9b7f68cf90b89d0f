// Configuration utilities: hashing, sum-of-loss costs and the distance heuristic.
#include "config_cost.hpp"

namespace lacam3 {

std::size_t ConfigHasher::operator()(const Config& config) const {
  std::size_t hash = config.size();
  for (int cell : config) {
    hash ^= static_cast<std::size_t>(cell) + 0x9e3779b97f4a7c15ULL + (hash << 6) + (hash >> 2);
  }
  return hash;
}

int edge_cost(const mapf::Instance& instance, const Config& from, const Config& to) {
  int cost = 0;
  for (int i = 0; i < instance.num_agents(); ++i) {
    const int goal = instance.goals[i];
    if (from[i] != goal || to[i] != goal) ++cost;
  }
  return cost;
}

int heuristic(const mapf::DistanceTable& distances, const Config& config) {
  int total = 0;
  for (int i = 0; i < static_cast<int>(config.size()); ++i) total += distances.get(i, config[i]);
  return total;
}

int path_loss(const mapf::Path& path) {
  if (path.empty()) return 0;
  const int goal = path.back();
  int loss = 0;
  for (std::size_t t = 1; t < path.size(); ++t) {
    if (path[t - 1] != goal || path[t] != goal) ++loss;
  }
  return loss;
}

}  // namespace lacam3
