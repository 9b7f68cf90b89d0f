// PairwiseHeuristic implementation.
#include "pairwise_heuristic.hpp"

#include <algorithm>
#include <map>

#include "cbs_search.hpp"
#include "vertex_cover.hpp"

namespace eecbs {

namespace {
constexpr long kPairNodeLimit = 4;
}

PairwiseHeuristic::PairValue PairwiseHeuristic::solve(const HLNode& node, int a1, int a2) {
  Problem pair;
  pair.grid = &context_->grid();
  pair.agents = {context_->problem().agents[a1], context_->problem().agents[a2]};
  pair.initial = {context_->table_for(node, a1), context_->table_for(node, a2)};
  SearchSettings settings = context_->settings();
  settings.suboptimality = 1.0;
  settings.heuristic = AdmissibleHeuristic::Cardinal;
  settings.learned_cost_to_go = false;
  settings.bypass = false;
  settings.node_limit = kPairNodeLimit;
  CbsSearch search(pair, settings, context_->deadline());
  const SearchOutcome out = search.run();
  ++pair_searches;
  ll_expanded += out.ll_expanded;
  PairValue value;
  switch (out.outcome) {
    case Outcome::Timeout:
      context_->timed_out = true;
      return value;
    case Outcome::NoSolution:
      value.weight = -1;
      return value;
    case Outcome::Solved:
      value.weight = out.cost - out.root_cost;
      break;
    case Outcome::NodeLimit:
      value.weight = std::max(0, out.lower_bound - out.root_cost);
      break;
  }
  value.cost1 = out.root_lengths[0];
  value.cost2 = out.root_lengths[1];
  return value;
}

int PairwiseHeuristic::value(const HLNode& node) {
  const int n = context_->num_agents();
  std::map<long long, std::pair<int, int>> pairs;  // ordered: deterministic
  for (const auto* list : {&node.conflicts, &node.unknown}) {
    for (const auto& c : *list) {
      const int lo = std::min(c->a1, c->a2), hi = std::max(c->a1, c->a2);
      pairs.emplace(static_cast<long long>(lo) * n + hi, std::make_pair(lo, hi));
    }
  }
  std::map<int, int> index;  // agent -> vertex of the dependency graph
  for (const auto& [key, ag] : pairs) {
    index.emplace(ag.first, 0);
    index.emplace(ag.second, 0);
  }
  int k = 0;
  for (auto& [agent, i] : index) i = k++;
  std::vector<int> weights(k * k, 0);
  std::vector<bool> counted(k, false);
  int delta = 0;
  for (const auto& [key, ag] : pairs) {
    // A node can hold hundreds of pairs, each with a small search and its MDDs: check the
    // budget per pair, not only inside the pair searches' high level.
    if (context_->deadline().expired()) {
      context_->timed_out = true;
      return 0;
    }
    const auto [a1, a2] = ag;
    auto& per_pair = memo_[key];
    ConstraintKey ckey = context_->key_for(node, {a1, a2});
    PairValue v;
    auto it = per_pair.find(ckey);
    if (it != per_pair.end()) {
      v = it->second;
      ++memo_hits;
    } else {
      v = solve(node, a1, a2);
      if (context_->timed_out) return 0;
      per_pair.emplace(std::move(ckey), v);
    }
    if (v.weight < 0) return -1;
    const int i = index[a1], j = index[a2];
    weights[i * k + j] = weights[j * k + i] = v.weight;
    if (!counted[i]) {
      delta += std::max(0, v.cost1 - context_->lower_bound(a1));
      counted[i] = true;
    }
    if (!counted[j]) {
      delta += std::max(0, v.cost2 - context_->lower_bound(a2));
      counted[j] = true;
    }
  }
  return weighted_vertex_cover(weights, k) + delta;
}

}  // namespace eecbs
