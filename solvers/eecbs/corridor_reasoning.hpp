// Corridor reasoning: two agents crossing a corridor in opposite directions.
#pragma once

#include "conflict.hpp"
#include "hl_node.hpp"
#include "search_context.hpp"

namespace eecbs {

// Returns a corridor conflict (range constraints on the far endpoints) replacing the
// standard `conflict`, or nullptr when the collision is not inside a corridor.
ConflictPtr find_corridor_conflict(const Conflict& conflict, const HLNode& node,
                                   SearchContext& context);

}  // namespace eecbs
