// Conflict detection between pairs of paths (vertex, swap and target conflicts).
#pragma once

#include <vector>

#include "conflict.hpp"
#include "paths.hpp"

namespace eecbs {

// Appends every conflict between a1's and a2's paths (agents stay at their last cell).
// With target reasoning, hitting a parked agent is a target conflict.
void find_pair_conflicts(int a1, const mapf::Path& p1, int a2, const mapf::Path& p2,
                         bool target_reasoning, std::vector<ConflictPtr>& out);

// Number of distinct agent pairs among the conflicts.
int count_conflicting_pairs(const std::vector<ConflictPtr>& a, const std::vector<ConflictPtr>& b,
                            int num_agents);

}  // namespace eecbs
