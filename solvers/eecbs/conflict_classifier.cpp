// ConflictClassifier implementation.
#include "conflict_classifier.hpp"

#include <algorithm>
#include <unordered_map>

#include "corridor_reasoning.hpp"
#include "rectangle_reasoning.hpp"

namespace eecbs {

namespace {

// True when every optimal path of the agent is forced through the conflicting step.
bool agent_cardinal(const mapf::Mdd* mdd, const mapf::Path& path, const Conflict& c) {
  if (c.t >= static_cast<int>(path.size())) return true;  // parked: must move away
  if (mdd == nullptr || c.t >= mdd->num_levels()) return false;
  if (!mdd->singleton_at(c.t, path[c.t])) return false;
  return !c.is_edge() || mdd->singleton_at(c.t - 1, path[c.t - 1]);
}

}  // namespace

Priority ConflictClassifier::cardinality(const Conflict& c, const HLNode& node) {
  const mapf::Path& p1 = context_->path(c.a1);
  const mapf::Path& p2 = context_->path(c.a2);
  const mapf::Mdd* m1 = c.t < static_cast<int>(p1.size()) ? mdds_->optimal(node, c.a1) : nullptr;
  const bool card1 = agent_cardinal(m1, p1, c);
  const mapf::Mdd* m2 = c.t < static_cast<int>(p2.size()) ? mdds_->optimal(node, c.a2) : nullptr;
  const bool card2 = agent_cardinal(m2, p2, c);
  if (card1 && card2) return Priority::Cardinal;
  return card1 || card2 ? Priority::Semi : Priority::Non;
}

ConflictPtr ConflictClassifier::reason(const ConflictPtr& con, const HLNode& node,
                                       Priority priority) {
  const SearchSettings& s = context_->settings();
  if (con->type == ConflictType::Target) return nullptr;
  if (s.corridor_reasoning) {
    if (ConflictPtr corridor = find_corridor_conflict(*con, node, *context_)) {
      auto copy = std::make_shared<Conflict>(*corridor);
      copy->priority = priority;
      return copy;
    }
  }
  const int a1 = con->a1, a2 = con->a2;
  const int len1 = static_cast<int>(context_->path(a1).size()) - 1;
  const int len2 = static_cast<int>(context_->path(a2).size()) - 1;
  if (s.rectangle_reasoning && !con->is_edge() && len1 == context_->lower_bound(a1) &&
      len2 == context_->lower_bound(a2) && context_->lower_bound(a1) > con->t &&
      context_->lower_bound(a2) > con->t) {
    const mapf::Mdd* m1 = mdds_->with_cost(node, a1, len1);
    const mapf::Mdd* m2 = mdds_->with_cost(node, a2, len2);
    if (ConflictPtr rect = find_rectangle_conflict(*con, context_->grid(), context_->path(a1),
                                                   context_->path(a2), *m1, *m2)) {
      return rect;
    }
  }
  return nullptr;
}

void ConflictClassifier::classify(HLNode& node) {
  const bool prioritize = context_->settings().prioritize_conflicts;
  for (const ConflictPtr& con : node.unknown) {
    if (context_->timed_out) break;
    Priority priority = Priority::Unknown;
    const int a1 = con->a1, a2 = con->a2;
    const bool shortest1 =
        static_cast<int>(context_->path(a1).size()) - 1 == context_->lower_bound(a1);
    const bool shortest2 =
        static_cast<int>(context_->path(a2).size()) - 1 == context_->lower_bound(a2);
    if (prioritize && (node.chosen_from == ChosenFrom::Cleanup || shortest1 || shortest2)) {
      priority = cardinality(*con, node);
    }
    ConflictPtr replaced = reason(con, node, priority);
    if (replaced) {
      node.conflicts.push_back(replaced);
      continue;
    }
    if (priority != con->priority) {
      auto copy = std::make_shared<Conflict>(*con);
      copy->priority = priority;
      node.conflicts.push_back(copy);
    } else {
      node.conflicts.push_back(con);
    }
  }
  node.unknown.clear();
  keep_best_per_pair(node.conflicts, context_->num_agents());
}

void keep_best_per_pair(std::vector<ConflictPtr>& conflicts, int num_agents) {
  std::unordered_map<long long, size_t> best;
  std::vector<ConflictPtr> kept;
  for (const auto& c : conflicts) {
    const long long key =
        static_cast<long long>(std::min(c->a1, c->a2)) * num_agents + std::max(c->a1, c->a2);
    auto it = best.find(key);
    if (it == best.end()) {
      best.emplace(key, kept.size());
      kept.push_back(c);
    } else if (prefer(*c, *kept[it->second])) {
      kept[it->second] = c;
    }
  }
  conflicts.swap(kept);
}

}  // namespace eecbs
