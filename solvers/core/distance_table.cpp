// DistanceTable: breadth-first search from each goal, one table per agent on demand.
#include "distance_table.hpp"

#include <stdexcept>

namespace mapf {

std::vector<int> bfs_distances(const Grid& grid, int source) {
  std::vector<int> dist(grid.size(), kInfinity);
  if (!grid.is_free(source)) return dist;
  std::vector<int> queue;
  queue.reserve(grid.num_free());
  dist[source] = 0;
  queue.push_back(source);
  for (std::size_t head = 0; head < queue.size(); ++head) {
    const int cell = queue[head];
    for (int next : grid.neighbors(cell)) {
      if (dist[next] != kInfinity) continue;
      dist[next] = dist[cell] + 1;
      queue.push_back(next);
    }
  }
  return dist;
}

DistanceTable::DistanceTable(const Instance& instance)
    : instance_(&instance), tables_(instance.num_agents()) {}

const std::vector<int>& DistanceTable::table(int agent) const {
  std::vector<int>& tab = tables_.at(agent);
  if (tab.empty()) tab = bfs_distances(*instance_->grid, instance_->goals[agent]);
  return tab;
}

int DistanceTable::get(int agent, int cell) const {
  const std::vector<int>& tab = table(agent);
  if (cell < 0 || cell >= static_cast<int>(tab.size())) return kInfinity;
  return tab[cell];
}

void DistanceTable::precompute_all() const {
  for (int agent = 0; agent < instance_->num_agents(); ++agent) table(agent);
}

}  // namespace mapf
