// LNode: a low-level node of LaCAM, a partial assignment "agent who[k] goes to where[k]".
#pragma once

#include <vector>

namespace lacam3 {

// A node of the lazily built breadth-first constraint tree under one configuration.
// The root constrains nobody; a child adds one agent's next cell to its parent's.
struct LNode {
  std::vector<int> who;
  std::vector<int> where;

  int depth() const { return static_cast<int>(who.size()); }
};

}  // namespace lacam3
