// Conflict detection implementation.
#include "conflict_detection.hpp"

#include <algorithm>
#include <unordered_set>

namespace eecbs {

void find_pair_conflicts(int a1, const mapf::Path& p1, int a2, const mapf::Path& p2,
                         bool target_reasoning, std::vector<ConflictPtr>& out) {
  const int n1 = static_cast<int>(p1.size());
  const int n2 = static_cast<int>(p2.size());
  const int common = std::min(n1, n2);
  for (int t = 0; t < common; ++t) {
    if (p1[t] == p2[t]) {
      if (target_reasoning && n1 == t + 1) {
        out.push_back(target_conflict(a1, a2, p1[t], t));
      } else if (target_reasoning && n2 == t + 1) {
        out.push_back(target_conflict(a2, a1, p1[t], t));
      } else {
        out.push_back(vertex_conflict(a1, a2, p1[t], t));
      }
    } else if (t + 1 < common && p1[t] == p2[t + 1] && p2[t] == p1[t + 1]) {
      out.push_back(edge_conflict(a1, a2, p1[t], p2[t], t + 1));
    }
  }
  if (n1 == n2) return;
  const bool first_shorter = n1 < n2;
  const int parked = first_shorter ? a1 : a2;
  const int mover = first_shorter ? a2 : a1;
  const mapf::Path& moving = first_shorter ? p2 : p1;
  const int cell = first_shorter ? p1.back() : p2.back();
  for (int t = common; t < static_cast<int>(moving.size()); ++t) {
    if (moving[t] != cell) continue;
    out.push_back(target_reasoning ? target_conflict(parked, mover, cell, t)
                                   : vertex_conflict(parked, mover, cell, t));
  }
}

int count_conflicting_pairs(const std::vector<ConflictPtr>& a, const std::vector<ConflictPtr>& b,
                            int num_agents) {
  std::unordered_set<long long> pairs;
  for (const auto* list : {&a, &b}) {
    for (const auto& c : *list) {
      const long long lo = std::min(c->a1, c->a2);
      const long long hi = std::max(c->a1, c->a2);
      pairs.insert(lo * num_agents + hi);
    }
  }
  return static_cast<int>(pairs.size());
}

}  // namespace eecbs
