// CollisionTable: enrolment, removal and per-step collision counts.
#include "collision_table.hpp"

#include <algorithm>

namespace lacam3 {

CollisionTable::CollisionTable(int num_cells) : agents_(num_cells), parked_since_(num_cells) {}

int CollisionTable::count_at(int cell, int t) const {
  const auto& column = agents_[cell];
  return t < static_cast<int>(column.size()) ? static_cast<int>(column[t].size()) : 0;
}

bool CollisionTable::at(int agent, int cell, int t) const {
  const auto& column = agents_[cell];
  if (t >= static_cast<int>(column.size())) return false;
  return std::find(column[t].begin(), column[t].end(), agent) != column[t].end();
}

int CollisionTable::step_cost(int from, int to, int t) const {
  int cost = count_at(to, t + 1);
  if (t + 1 < static_cast<int>(agents_[from].size())) {
    for (int other : agents_[from][t + 1]) {
      if (at(other, to, t)) ++cost;
    }
  }
  for (int since : parked_since_[to]) {
    if (t + 1 > since) ++cost;
  }
  return cost;
}

int CollisionTable::last_visit(int cell) const {
  const auto& column = agents_[cell];
  for (int t = static_cast<int>(column.size()) - 1; t >= 0; --t) {
    if (!column[t].empty()) return t;
  }
  return -1;
}

// Collisions the path has with the others, counted once per step as in step_cost, plus
// others passing over its parking cell after it has arrived.
void CollisionTable::adjust_collisions(const mapf::Path& path, int sign) {
  for (std::size_t t = 1; t < path.size(); ++t) {
    collisions_ += sign * step_cost(path[t - 1], path[t], static_cast<int>(t) - 1);
  }
  const int end = static_cast<int>(path.size()) - 1;
  const auto& column = agents_[path.back()];
  for (int t = end + 1; t < static_cast<int>(column.size()); ++t) {
    collisions_ += sign * static_cast<long>(column[t].size());
  }
}

void CollisionTable::enroll(int agent, const mapf::Path& path) {
  if (path.empty()) return;
  adjust_collisions(path, +1);
  for (std::size_t t = 0; t < path.size(); ++t) {
    auto& column = agents_[path[t]];
    if (column.size() <= t) column.resize(t + 1);
    column[t].push_back(agent);
  }
  parked_since_[path.back()].push_back(static_cast<int>(path.size()) - 1);
  horizon_ = std::max(horizon_, static_cast<int>(path.size()));
}

void CollisionTable::remove(int agent, const mapf::Path& path) {
  if (path.empty()) return;
  for (std::size_t t = 0; t < path.size(); ++t) {
    auto& entry = agents_[path[t]][t];
    auto it = std::find(entry.begin(), entry.end(), agent);
    if (it != entry.end()) entry.erase(it);
  }
  auto& parked = parked_since_[path.back()];
  auto it = std::find(parked.begin(), parked.end(), static_cast<int>(path.size()) - 1);
  if (it != parked.end()) parked.erase(it);
  adjust_collisions(path, -1);
}

}  // namespace lacam3
