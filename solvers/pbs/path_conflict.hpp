// Pairwise path conflict test: vertex, swap and target conflicts.
#pragma once

#include "paths.hpp"

namespace pbs {

// True when the two agents collide: same cell at a timestep, swapped cells between two
// timesteps, or one passing the other's last cell after that agent has stopped there.
bool paths_conflict(const mapf::Path& a, const mapf::Path& b);

}  // namespace pbs
