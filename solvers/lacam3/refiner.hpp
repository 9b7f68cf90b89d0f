// Refiner: iterative refinement of a solution (Okumura et al. 2021; LNS, Li et al. 2021).
#pragma once

#include <functional>
#include <vector>

#include "distance_table.hpp"
#include "instance.hpp"
#include "paths.hpp"

namespace lacam3 {

// Replans random groups of agents one group at a time against everybody else's paths,
// keeping a group's new paths when their total loss does not grow. Returns the refined
// solution as configurations (empty on an empty input or when `stop()` turned true).
std::vector<mapf::Config> refine(const mapf::Instance& instance,
                                 const mapf::DistanceTable& distances,
                                 const std::vector<mapf::Config>& solution, unsigned seed,
                                 const std::function<bool()>& stop);

}  // namespace lacam3
