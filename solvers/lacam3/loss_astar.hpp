// LossAStar: single-agent space-time A* minimising path loss among fixed other paths.
#pragma once

#include <functional>

#include "collision_table.hpp"
#include "distance_table.hpp"
#include "grid.hpp"
#include "paths.hpp"

namespace lacam3 {

// A collision-free path for `agent` from `start` to its goal that avoids every path in
// `others` (vertex, swap, parked agents) and lets the agent rest at its goal forever,
// with loss at most `loss_bound`. Waiting on the goal is free until the agent leaves it
// again. Empty when none exists, the bound is too tight, or `stop()` turns true.
mapf::Path plan_loss_path(const mapf::Grid& grid, const mapf::DistanceTable& distances,
                          const CollisionTable& others, int agent, int start, int goal,
                          int loss_bound, const std::function<bool()>& stop);

}  // namespace lacam3
