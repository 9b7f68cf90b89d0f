// Validator: checks that paths are a feasible MAPF solution (or partial solution).
#pragma once

#include <string>

#include "instance.hpp"
#include "paths.hpp"

namespace mapf {

struct Validation {
  bool ok = true;
  std::string reason;  // empty when ok
};

// Checks one non-empty path per agent starting at its start, every cell free, each step
// a wait or a move to a 4-neighbour, and no vertex or swap conflict at any timestep, with
// each agent staying at its last cell after its path ends. With `require_goals`, every
// path must also end at its agent's goal.
Validation validate(const Instance& instance, const Paths& paths, bool require_goals);

}  // namespace mapf
