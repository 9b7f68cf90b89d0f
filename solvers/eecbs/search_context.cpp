// SearchContext implementation.
#include "search_context.hpp"

#include <algorithm>

namespace eecbs {

SearchContext::SearchContext(const Problem& problem, const SearchSettings& settings,
                             const mapf::Deadline& deadline)
    : problem_(&problem),
      settings_(&settings),
      deadline_(&deadline),
      paths_(problem.num_agents(), nullptr),
      lower_bounds_(problem.num_agents(), 0),
      astar_(*problem.grid),
      avoid_(problem.grid->size()) {}

void SearchContext::load(const HLNode& node) {
  std::vector<bool> done(num_agents(), false);
  for (const HLNode* n = &node; n != nullptr; n = n->parent) {
    for (const auto& p : n->paths) {
      if (done[p.agent]) continue;
      done[p.agent] = true;
      paths_[p.agent] = &p.path;
      lower_bounds_[p.agent] = p.lower_bound;
    }
  }
}

void SearchContext::set_path(int agent, const mapf::Path* path, int lower_bound) {
  paths_[agent] = path;
  lower_bounds_[agent] = lower_bound;
}

void SearchContext::restore(const std::vector<const mapf::Path*>& paths,
                            const std::vector<int>& lbs) {
  paths_ = paths;
  lower_bounds_ = lbs;
}

mapf::ConstraintTable SearchContext::table_for(const HLNode& node, int agent) const {
  mapf::ConstraintTable table = problem_->initial[agent];
  for (const HLNode* n = &node; n != nullptr; n = n->parent) {
    for (const auto& c : n->constraints) apply_constraint(c, agent, table);
  }
  return table;
}

ConstraintKey SearchContext::key_for(const HLNode& node, std::initializer_list<int> agents) const {
  ConstraintKey key;
  for (const HLNode* n = &node; n != nullptr; n = n->parent) {
    for (const auto& c : n->constraints) {
      for (int a : agents) {
        if (c.affects(a)) {
          key.items.push_back(c);
          break;
        }
      }
    }
  }
  std::sort(key.items.begin(), key.items.end());
  return key;
}

mapf::PathResult SearchContext::plan(const HLNode& node, int agent, int lower_bound, double w) {
  const mapf::ConstraintTable table = table_for(node, agent);
  avoid_.clear();
  for (int other = 0; other < num_agents(); ++other) {
    if (other != agent && paths_[other] != nullptr) avoid_.add_path(*paths_[other]);
  }
  const uint32_t seed = settings_->seed * 2654435761U + static_cast<uint32_t>(agent);
  mapf::PathResult result =
      astar_.find_path(problem_->agents[agent], table, &avoid_, lower_bound, w, deadline_, seed);
  ll_expanded += result.expanded;
  ++ll_searches;
  if (result.timed_out) timed_out = true;
  return result;
}

int SearchContext::optimal_cost(const mapf::ConstraintTable& table, int agent) {
  mapf::PathResult result =
      astar_.find_path(problem_->agents[agent], table, nullptr, 0, 1.0, deadline_, 0);
  ll_expanded += result.expanded;
  ++ll_searches;
  if (result.timed_out) {
    timed_out = true;
    return -1;
  }
  return result.path.empty() ? mapf::kForever : static_cast<int>(result.path.size()) - 1;
}

}  // namespace eecbs
