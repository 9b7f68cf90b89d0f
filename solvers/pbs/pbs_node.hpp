// PbsNode: one node of the priority tree — a new priority pair and the paths it changed.
#pragma once

#include <deque>
#include <utility>
#include <vector>

#include "paths.hpp"

namespace pbs {

// An unordered pair of agents whose current paths collide.
using AgentPair = std::pair<int, int>;

struct PbsNode {
  int parent = -1;  // index of the parent node; -1 at the root
  int low = -1;     // the priority added here: `low` avoids `high` (both -1 at the root)
  int high = -1;
  // Paths replanned in this node; a deque so that pointers to them stay valid.
  std::deque<std::pair<int, mapf::Path>> new_paths;
  long cost = 0;  // sum over agents of path length (arrival at goal)
  // Colliding pairs of the node's paths; the search branches on the last one.
  std::vector<AgentPair> conflicts;
};

}  // namespace pbs
