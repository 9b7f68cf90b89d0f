// Rectangle reasoning: two agents crossing a rectangle of Manhattan-optimal paths.
#pragma once

#include "conflict.hpp"
#include "grid.hpp"
#include "mdd.hpp"
#include "paths.hpp"

namespace eecbs {

// Returns a rectangle conflict (barrier constraints) replacing the vertex `conflict`
// between two agents on shortest paths, or nullptr. m1, m2: the agents' MDDs at their
// current path costs.
ConflictPtr find_rectangle_conflict(const Conflict& conflict, const mapf::Grid& grid,
                                    const mapf::Path& p1, const mapf::Path& p2, const mapf::Mdd& m1,
                                    const mapf::Mdd& m2);

}  // namespace eecbs
