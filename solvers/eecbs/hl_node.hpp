// HLNode: one node of the constraint tree, storing only what differs from its parent.
#pragma once

#include <list>
#include <vector>

#include "conflict.hpp"
#include "paths.hpp"

namespace eecbs {

enum class ChosenFrom { None, Cleanup, Open, Focal };

struct NewPath {
  int agent;
  mapf::Path path;
  int lower_bound;  // lower bound on this agent's optimal cost under the node's constraints
};

struct HLNode {
  HLNode* parent = nullptr;
  long id = 0;  // generation order, the final tie-break
  int depth = 0;
  std::vector<Constraint> constraints;  // added by the branch that created this node
  std::list<NewPath> paths;             // stable addresses: the search points into them

  int g = 0;               // sum of per-agent lower bounds
  int h = 0;               // admissible estimate of the remaining cost increase
  int soc = 0;             // sum of costs of the node's paths
  int cost_to_go = 0;      // inadmissible estimate: f^ = soc + cost_to_go
  int distance_to_go = 0;  // number of conflicting agent pairs
  bool h_computed = false;
  ChosenFrom chosen_from = ChosenFrom::None;

  std::vector<ConflictPtr> conflicts;  // classified, one per agent pair
  std::vector<ConflictPtr> unknown;    // found but not yet classified
  ConflictPtr chosen;
  std::vector<HLNode*> children;

  int f() const { return g + h; }
  int f_hat() const { return soc + cost_to_go; }
  bool conflict_free() const { return conflicts.empty() && unknown.empty(); }
};

}  // namespace eecbs
