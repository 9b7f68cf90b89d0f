// Constraint: one high-level CBS constraint and how it enters an agent's ConstraintTable.
#pragma once

#include <cstddef>
#include <vector>

#include "constraint_table.hpp"

namespace eecbs {

enum class ConstraintType {
  Vertex,     // agent not at cell at t_min
  Edge,       // agent not moving cell -> cell2 arriving at t_min
  Range,      // agent not at cell at any t in [t_min, t_max]
  LeqLength,  // agent's path ends by t_min; every other agent avoids cell from t_min on
  GLength,    // agent's path ends after t_min
};

struct Constraint {
  ConstraintType type;
  int agent;
  int cell;
  int cell2;
  int t_min;
  int t_max;

  static Constraint vertex(int agent, int cell, int t) {
    return {ConstraintType::Vertex, agent, cell, -1, t, t};
  }
  static Constraint edge(int agent, int from, int to, int t) {
    return {ConstraintType::Edge, agent, from, to, t, t};
  }
  static Constraint range(int agent, int cell, int t_min, int t_max) {
    return {ConstraintType::Range, agent, cell, -1, t_min, t_max};
  }
  static Constraint leq_length(int agent, int goal, int t) {
    return {ConstraintType::LeqLength, agent, goal, -1, t, t};
  }
  static Constraint g_length(int agent, int goal, int t) {
    return {ConstraintType::GLength, agent, goal, -1, t, t};
  }

  // True when the constraint changes what `other` may do.
  bool affects(int other) const { return agent == other || type == ConstraintType::LeqLength; }
  bool operator==(const Constraint& o) const {
    return type == o.type && agent == o.agent && cell == o.cell && cell2 == o.cell2 &&
           t_min == o.t_min && t_max == o.t_max;
  }
  bool operator<(const Constraint& o) const;
};

// Adds to `table` what `c` means for agent `agent` (nothing when it does not affect it).
void apply_constraint(const Constraint& c, int agent, mapf::ConstraintTable& table);

// True when `path` breaks `c` (for the constrained agent itself).
bool path_violates(const std::vector<int>& path, const Constraint& c);

// A canonical, hashable description of a set of constraints (sorted, duplicates kept).
struct ConstraintKey {
  std::vector<Constraint> items;
  bool operator==(const ConstraintKey& o) const { return items == o.items; }
};

struct ConstraintKeyHash {
  size_t operator()(const ConstraintKey& key) const;
};

}  // namespace eecbs
