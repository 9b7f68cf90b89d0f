// MddCache implementation.
#include "mdd_cache.hpp"

namespace eecbs {

namespace {
constexpr size_t kMaxEntriesPerAgent = 4096;
}

MddCache::Entry& MddCache::entry(const HLNode& node, int agent) {
  auto& table = per_agent_[agent];
  if (table.size() >= kMaxEntriesPerAgent) table.clear();
  return table[context_->key_for(node, {agent})];
}

const mapf::Mdd* MddCache::build(Entry& e, const mapf::ConstraintTable& table, int agent,
                                 int cost) {
  auto it = e.by_cost.find(cost);
  if (it != e.by_cost.end()) return it->second.get();
  const auto& query = context_->problem().agents[agent];
  auto mdd = std::make_unique<mapf::Mdd>(context_->grid(), table, query.start, query.goal,
                                         *query.dist, cost);
  const mapf::Mdd* raw = mdd.get();
  e.by_cost.emplace(cost, std::move(mdd));
  return raw;
}

const mapf::Mdd* MddCache::optimal(const HLNode& node, int agent) {
  Entry& e = entry(node, agent);
  const mapf::ConstraintTable table = context_->table_for(node, agent);
  if (e.optimal_cost < 0) {
    // The node's lower bound is usually the optimum or close to it: try a few costs
    // before falling back to an exact search.
    const int lb = context_->lower_bound(agent);
    const int path_cost = static_cast<int>(context_->path(agent).size()) - 1;
    for (int cost = lb; cost <= std::min(lb + 2, path_cost) && e.optimal_cost < 0; ++cost) {
      if (!build(e, table, agent, cost)->empty()) e.optimal_cost = cost;
    }
    if (e.optimal_cost < 0) {
      const int cost = context_->optimal_cost(table, agent);
      if (cost < 0 || cost >= mapf::kForever) return nullptr;
      e.optimal_cost = cost;
    }
  }
  const mapf::Mdd* mdd = build(e, table, agent, e.optimal_cost);
  return mdd->empty() ? nullptr : mdd;
}

const mapf::Mdd* MddCache::with_cost(const HLNode& node, int agent, int cost) {
  Entry& e = entry(node, agent);
  auto it = e.by_cost.find(cost);
  if (it != e.by_cost.end()) return it->second.get();
  const mapf::ConstraintTable table = context_->table_for(node, agent);
  return build(e, table, agent, cost);
}

}  // namespace eecbs
