// Scatter: collision-averse bounded-length single-agent paths, then next-cell hints.
#include "scatter.hpp"

#include <algorithm>
#include <numeric>
#include <queue>
#include <tuple>

#include "config_cost.hpp"

namespace lacam3 {

namespace {

// A* entry: fewest collisions first, then f, then cell id (for determinism).
struct ScatterEntry {
  int collisions;
  int f;
  int g;
  int cell;
  int parent;
  bool operator>(const ScatterEntry& o) const {
    return std::tie(collisions, f, cell) > std::tie(o.collisions, o.f, o.cell);
  }
};

}  // namespace

Scatter::Scatter(const mapf::Instance& instance, const mapf::DistanceTable& distances, int margin,
                 unsigned seed)
    : instance_(instance),
      distances_(distances),
      margin_(margin),
      rng_(seed),
      table_(instance.grid->size()),
      paths_(instance.num_agents()),
      hints_(instance.num_agents()) {}

// Cells are closed once (no revisits, never back to the start), so a path is simple and
// its timestep at a cell is its index.
mapf::Path Scatter::plan(int agent) const {
  const int start = instance_.starts[agent];
  const int goal = instance_.goals[agent];
  const int bound = distances_.get(agent, start) + margin_;
  std::unordered_map<int, int> parent_of;
  std::priority_queue<ScatterEntry, std::vector<ScatterEntry>, std::greater<ScatterEntry>> open;
  open.push({0, distances_.get(agent, start), 0, start, kNone});
  while (!open.empty()) {
    const ScatterEntry top = open.top();
    open.pop();
    if (!parent_of.emplace(top.cell, top.parent).second) continue;
    if (top.cell == goal) {
      mapf::Path path;
      for (int c = goal; c != kNone; c = parent_of[c]) path.push_back(c);
      std::reverse(path.begin(), path.end());
      return path;
    }
    for (int next : instance_.grid->neighbors(top.cell)) {
      const int f = top.g + 1 + distances_.get(agent, next);
      if (next == start || parent_of.count(next) != 0 || f > bound) continue;
      open.push(
          {top.collisions + table_.step_cost(top.cell, next, top.g), f, top.g + 1, next, top.cell});
    }
  }
  return {};
}

void Scatter::build(const mapf::Deadline& deadline, double stop_at) {
  const int n = instance_.num_agents();
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  long previous = 0;
  for (int round = 0; round < 2 || table_.collisions() < previous; ++round) {
    previous = table_.collisions();
    std::shuffle(order.begin(), order.end(), rng_);
    for (int agent : order) {
      if (deadline.elapsed() >= stop_at) break;
      table_.remove(agent, paths_[agent]);
      mapf::Path path = plan(agent);
      if (!path.empty()) paths_[agent] = std::move(path);
      table_.enroll(agent, paths_[agent]);
    }
    if (table_.collisions() == 0 || deadline.elapsed() >= stop_at) break;
  }
  for (int agent = 0; agent < n; ++agent) {
    const mapf::Path& path = paths_[agent];
    for (std::size_t t = 0; t + 1 < path.size(); ++t) hints_[agent][path[t]] = path[t + 1];
  }
}

int Scatter::next_cell(int agent, int cell) const {
  const auto& hints = hints_[agent];
  auto it = hints.find(cell);
  return it == hints.end() ? kNone : it->second;
}

}  // namespace lacam3
