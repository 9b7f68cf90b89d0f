// MddCache: memoised MDDs per agent and branch constraints.
#pragma once

#include <memory>
#include <unordered_map>
#include <vector>

#include "constraint.hpp"
#include "hl_node.hpp"
#include "mdd.hpp"
#include "search_context.hpp"

namespace eecbs {

class MddCache {
 public:
  explicit MddCache(SearchContext& context)
      : context_(&context), per_agent_(context.num_agents()) {}

  // MDD of the agent's optimal-cost paths under the node's constraints (nullptr on
  // timeout or when no path exists).
  const mapf::Mdd* optimal(const HLNode& node, int agent);
  // MDD of the agent's paths of exactly `cost` under the node's constraints.
  const mapf::Mdd* with_cost(const HLNode& node, int agent, int cost);

 private:
  struct Entry {
    int optimal_cost = -1;
    std::unordered_map<int, std::unique_ptr<mapf::Mdd>> by_cost;
  };
  Entry& entry(const HLNode& node, int agent);
  const mapf::Mdd* build(Entry& e, const mapf::ConstraintTable& table, int agent, int cost);

  SearchContext* context_;
  std::vector<std::unordered_map<ConstraintKey, Entry, ConstraintKeyHash>> per_agent_;
};

}  // namespace eecbs
