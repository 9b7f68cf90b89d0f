// PriorityGraph: the partial order of agent priorities built up along a PBS branch.
#pragma once

#include <vector>

namespace pbs {

// A DAG on agents; an edge low -> high says `low` must avoid `high`'s path.
class PriorityGraph {
 public:
  explicit PriorityGraph(int num_agents);

  void clear();
  void add(int low, int high);
  // Removes the edge low -> high.
  void remove(int low, int high);

  // Agents transitively above / below `agent` (the agent itself excluded), as flags.
  std::vector<char> higher_than(int agent) const;
  std::vector<char> lower_than(int agent) const;
  // rank[agent]: a topological position, higher-priority agents first, deterministic.
  std::vector<int> topological_ranks() const;
  int num_agents() const { return static_cast<int>(higher_.size()); }

 private:
  static std::vector<char> reachable(const std::vector<std::vector<int>>& edges, int from);

  std::vector<std::vector<int>> higher_;  // direct higher neighbours of each agent
  std::vector<std::vector<int>> lower_;   // direct lower neighbours of each agent
};

}  // namespace pbs
