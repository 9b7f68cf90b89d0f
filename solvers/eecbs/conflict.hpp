// Conflict: a collision between two agents' paths and the two constraint sets that split it.
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "constraint.hpp"

namespace eecbs {

// Lower values are chosen first.
enum class ConflictType { Target = 0, Corridor = 1, Rectangle = 2, Standard = 3 };
enum class Priority { Cardinal = 0, Semi = 1, Non = 2, Unknown = 3 };

struct Conflict {
  int a1 = -1;
  int a2 = -1;
  ConflictType type = ConflictType::Standard;
  Priority priority = Priority::Unknown;
  int secondary = 0;  // earliest timestep: earlier conflicts first
  uint32_t tie = 0;   // deterministic tie-break
  // Where and when it happened (for reasoning on the original collision).
  int cell1 = -1;                        // a1's cell (vertex: the shared cell)
  int cell2 = -1;                        // a2's cell for swaps, -1 for vertex conflicts
  int t = 0;                             // timestep of the collision (arrival for swaps)
  std::vector<Constraint> constraints1;  // child 1
  std::vector<Constraint> constraints2;  // child 2

  bool is_edge() const { return cell2 >= 0; }
};

using ConflictPtr = std::shared_ptr<const Conflict>;

ConflictPtr vertex_conflict(int a1, int a2, int cell, int t);
ConflictPtr edge_conflict(int a1, int a2, int from1, int from2, int t);
// a1 sits at its goal `cell` (arrived before t) when a2 is there at t.
ConflictPtr target_conflict(int parked, int other, int cell, int t);

// True when `a` should be resolved before `b`.
bool prefer(const Conflict& a, const Conflict& b);

}  // namespace eecbs
