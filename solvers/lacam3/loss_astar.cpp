// LossAStar: space-time A* over (cell, time), time capped where the table turns static.
#include "loss_astar.hpp"

#include <algorithm>
#include <queue>
#include <tuple>
#include <unordered_map>
#include <vector>

namespace lacam3 {

namespace {

struct SearchNode {
  int cell;
  int t;
  int g;
  int parent;  // index in the node list, -1 at the start
};

struct OpenEntry {
  int f;
  int g;
  int index;
  // Smallest f first; among equals the deeper node, then the older one.
  bool operator<(const OpenEntry& o) const {
    return std::make_tuple(-f, g, -index) < std::make_tuple(-o.f, o.g, -o.index);
  }
};

constexpr int kStopCheckInterval = 1024;

mapf::Path backtrack(const std::vector<SearchNode>& nodes, int index) {
  mapf::Path path(nodes[index].t + 1);
  for (int i = index; i >= 0; i = nodes[i].parent) path[nodes[i].t] = nodes[i].cell;
  return path;
}

}  // namespace

mapf::Path plan_loss_path(const mapf::Grid& grid, const mapf::DistanceTable& distances,
                          const CollisionTable& others, int agent, int start, int goal,
                          int loss_bound, const std::function<bool()>& stop) {
  if (others.is_parking(goal)) return {};
  const int free_after = others.last_visit(goal);  // resting needs t > free_after
  const int cap = others.horizon();                // from here on nothing moves
  const long stride = cap + 1;
  auto key = [&](int cell, int t) { return cell * stride + std::min(t, cap); };

  std::vector<SearchNode> nodes{{start, 0, 0, -1}};
  std::priority_queue<OpenEntry> open;
  std::unordered_map<long, int> best_g{{key(start, 0), 0}};
  open.push({distances.get(agent, start), 0, 0});
  for (long expanded = 0; !open.empty(); ++expanded) {
    if (expanded % kStopCheckInterval == 0 && stop()) return {};
    const OpenEntry top = open.top();
    open.pop();
    const SearchNode node = nodes[top.index];
    if (best_g[key(node.cell, node.t)] < node.g) continue;
    if (node.cell == goal && node.t > free_after) return backtrack(nodes, top.index);
    std::vector<int> moves = grid.neighbors(node.cell);
    moves.push_back(node.cell);
    for (int next : moves) {
      if (others.step_cost(node.cell, next, node.t) != 0) continue;
      const int g = node.g + (node.cell == goal && next == goal ? 0 : 1);
      const int f = g + distances.get(agent, next);
      if (f > loss_bound) continue;
      const long k = key(next, node.t + 1);
      auto it = best_g.find(k);
      if (it != best_g.end() && it->second <= g) continue;
      best_g[k] = g;
      nodes.push_back({next, node.t + 1, g, top.index});
      open.push({f, g, static_cast<int>(nodes.size()) - 1});
    }
  }
  return {};
}

}  // namespace lacam3
