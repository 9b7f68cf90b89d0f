// PairwiseHeuristic: the WDG admissible heuristic built from memoised 2-agent searches.
#pragma once

#include <unordered_map>
#include <vector>

#include "constraint.hpp"
#include "hl_node.hpp"
#include "search_context.hpp"

namespace eecbs {

// For every conflicting pair, the extra cost an optimal joint plan of the two agents
// needs over their individual optima (a small optimal CBS under the node's constraints,
// cut off after a few expansions and then using its lower bound), memoised by the
// pair's constraints. h = minimum weighted vertex cover of those weights plus the gap
// between each involved agent's optimum and its stored lower bound.
class PairwiseHeuristic {
 public:
  explicit PairwiseHeuristic(SearchContext& context) : context_(&context) {}

  // The node's WDG value, or -1 when some pair has no joint solution (the node is dead).
  // Check context.timed_out afterwards. The context must be loaded with the node.
  int value(const HLNode& node);

  long pair_searches = 0;
  long memo_hits = 0;
  long ll_expanded = 0;

 private:
  struct PairValue {
    int weight = 0;  // -1: no joint solution
    int cost1 = 0;   // individual optimal costs
    int cost2 = 0;
  };
  PairValue solve(const HLNode& node, int a1, int a2);

  SearchContext* context_;
  std::unordered_map<long long, std::unordered_map<ConstraintKey, PairValue, ConstraintKeyHash>>
      memo_;
};

}  // namespace eecbs
