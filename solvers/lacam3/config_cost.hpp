// Configuration utilities: hashing, the sum-of-loss edge cost and the distance heuristic.
#pragma once

#include <cstddef>

#include "distance_table.hpp"
#include "instance.hpp"
#include "paths.hpp"

namespace lacam3 {

using mapf::Config;

// "No agent", "no cell" or "not decided yet" wherever a cell id or agent id is expected.
inline constexpr int kNone = -1;

struct ConfigHasher {
  std::size_t operator()(const Config& config) const;
};

// Agents that are not resting at their goal during the step from `from` to `to`
// (the sum-of-loss cost LaCAM* minimises).
int edge_cost(const mapf::Instance& instance, const Config& from, const Config& to);

// Sum over agents of the distance to their goal: admissible for sum of loss.
int heuristic(const mapf::DistanceTable& distances, const Config& config);

// Loss of one path: steps in which the agent is not resting at the path's last cell.
int path_loss(const mapf::Path& path);

}  // namespace lacam3
