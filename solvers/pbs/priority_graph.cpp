// PriorityGraph: adjacency lists, reachability and a topological ranking.
#include "priority_graph.hpp"

#include <algorithm>
#include <utility>

namespace pbs {

PriorityGraph::PriorityGraph(int num_agents) : higher_(num_agents), lower_(num_agents) {}

void PriorityGraph::clear() {
  for (auto& list : higher_) list.clear();
  for (auto& list : lower_) list.clear();
}

void PriorityGraph::add(int low, int high) {
  // Sorted lists: the topological ranking visits neighbours in increasing agent order.
  auto insert = [](std::vector<int>& list, int value) {
    list.insert(std::lower_bound(list.begin(), list.end(), value), value);
  };
  insert(higher_[low], high);
  insert(lower_[high], low);
}

void PriorityGraph::remove(int low, int high) {
  auto drop = [](std::vector<int>& list, int value) {
    auto it = std::lower_bound(list.begin(), list.end(), value);
    if (it != list.end() && *it == value) list.erase(it);
  };
  drop(higher_[low], high);
  drop(lower_[high], low);
}

std::vector<char> PriorityGraph::reachable(const std::vector<std::vector<int>>& edges, int from) {
  std::vector<char> seen(edges.size(), 0);
  std::vector<int> stack(edges[from].begin(), edges[from].end());
  while (!stack.empty()) {
    const int a = stack.back();
    stack.pop_back();
    if (seen[a]) continue;
    seen[a] = 1;
    for (int b : edges[a]) {
      if (!seen[b]) stack.push_back(b);
    }
  }
  return seen;
}

std::vector<char> PriorityGraph::higher_than(int agent) const { return reachable(higher_, agent); }

std::vector<char> PriorityGraph::lower_than(int agent) const { return reachable(lower_, agent); }

std::vector<int> PriorityGraph::topological_ranks() const {
  // Depth-first post-order along "higher" edges puts every agent after all agents above it;
  // roots and neighbours in increasing agent order, as the reference PBS orders them
  // (which decides the replanning order of agents the priorities leave unordered).
  const int n = num_agents();
  std::vector<int> rank(n, -1);
  std::vector<char> visited(n, 0);
  std::vector<std::pair<int, std::size_t>> stack;
  int next_rank = 0;
  for (int root = 0; root < n; ++root) {
    if (visited[root]) continue;
    visited[root] = 1;
    stack.emplace_back(root, 0);
    while (!stack.empty()) {
      auto& [agent, edge] = stack.back();
      if (edge < higher_[agent].size()) {
        const int up = higher_[agent][edge++];
        if (!visited[up]) {
          visited[up] = 1;
          stack.emplace_back(up, 0);
        }
        continue;
      }
      rank[agent] = next_rank++;
      stack.pop_back();
    }
  }
  return rank;
}

}  // namespace pbs
