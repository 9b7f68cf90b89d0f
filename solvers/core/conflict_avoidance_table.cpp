// ConflictAvoidanceTable implementation.
#include "conflict_avoidance_table.hpp"

#include <algorithm>
#include <limits>

namespace mapf {

namespace {
constexpr int kNever = std::numeric_limits<int>::max();
}

ConflictAvoidanceTable::ConflictAvoidanceTable(int num_cells)
    : occupancy_(num_cells), parked_from_(num_cells, kNever), parked_count_(num_cells, 0) {}

void ConflictAvoidanceTable::clear() {
  for (int cell : touched_) {
    occupancy_[cell].clear();
    parked_from_[cell] = kNever;
    parked_count_[cell] = 0;
  }
  touched_.clear();
  last_t_ = 0;
}

void ConflictAvoidanceTable::add_path(const Path& path) {
  if (path.empty()) return;
  const int last = static_cast<int>(path.size()) - 1;
  for (int t = 0; t <= last; ++t) {
    auto& row = occupancy_[path[t]];
    if (row.empty() && parked_count_[path[t]] == 0) touched_.push_back(path[t]);
    if (static_cast<int>(row.size()) <= t) row.resize(t + 1, 0);
    ++row[t];
  }
  const int goal = path[last];
  parked_from_[goal] = std::min(parked_from_[goal], last);
  ++parked_count_[goal];
  last_t_ = std::max(last_t_, last);
}

int ConflictAvoidanceTable::count(int cell, int t) const {
  const auto& row = occupancy_[cell];
  return t < static_cast<int>(row.size()) ? row[t] : 0;
}

int ConflictAvoidanceTable::conflicts_for_step(int from, int to, int t) const {
  if (touched_.empty()) return 0;
  int conflicts = count(to, t);
  if (from != to && t > 0 && count(to, t - 1) > 0 && count(from, t) > 0) ++conflicts;
  if (parked_from_[to] < t) ++conflicts;
  return conflicts;
}

}  // namespace mapf
