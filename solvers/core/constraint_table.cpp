// ConstraintTable implementation: hash map from cell / move to forbidden time ranges.
#include "constraint_table.hpp"

#include <algorithm>

namespace mapf {

void ConstraintTable::add_range(long long key, int t_min, int t_max) {
  ranges_[key].emplace_back(t_min, t_max);
  // The last timestep at which the table still changes: the end of a finite range, or
  // the start of an infinite one.
  max_finite_t_ = std::max(max_finite_t_, t_max >= kForever ? t_min : t_max);
}

void ConstraintTable::block_vertex(int cell, int t_min, int t_max) {
  add_range(cell, t_min, t_max);
}

void ConstraintTable::block_edge(int from, int to, int t_min, int t_max) {
  add_range(edge_key(from, to), t_min, t_max);
}

void ConstraintTable::limit_length_max(int t) { length_max_ = std::min(length_max_, t); }

void ConstraintTable::limit_length_min(int t) { length_min_ = std::max(length_min_, t); }

bool ConstraintTable::blocked(long long key, int t) const {
  auto it = ranges_.find(key);
  if (it == ranges_.end()) return false;
  for (const auto& [lo, hi] : it->second) {
    if (lo <= t && t < hi) return true;
  }
  return false;
}

bool ConstraintTable::vertex_blocked(int cell, int t) const {
  return !ranges_.empty() && blocked(cell, t);
}

bool ConstraintTable::edge_blocked(int from, int to, int t) const {
  return !ranges_.empty() && blocked(edge_key(from, to), t);
}

int ConstraintTable::holding_time(int goal) const {
  int earliest = length_min_;
  auto it = ranges_.find(goal);
  if (it != ranges_.end()) {
    for (const auto& range : it->second) earliest = std::max(earliest, range.second);
  }
  return earliest >= kForever ? kForever : earliest;
}

// length_max is left out on purpose: searches enforce it through the path cost, and a
// large makespan limit would otherwise stop them from collapsing time.
int ConstraintTable::last_constrained_timestep() const {
  return std::max(max_finite_t_, length_min_);
}

}  // namespace mapf
