// Scatter: space-utilisation optimisation (SUO, Han & Yu 2022) as PIBT hints.
#pragma once

#include <random>
#include <unordered_map>
#include <vector>

#include "collision_table.hpp"
#include "deadline.hpp"
#include "distance_table.hpp"
#include "instance.hpp"

namespace lacam3 {

// Per agent a near-shortest path (at most `margin` longer) chosen to collide little with
// the others', improved in rounds of sequential replanning while collisions decrease.
// PIBT then tries each agent's next cell on its path first.
class Scatter {
 public:
  Scatter(const mapf::Instance& instance, const mapf::DistanceTable& distances, int margin,
          unsigned seed);

  // Runs the rounds until no improvement or `stop_at` CPU seconds of `deadline`.
  void build(const mapf::Deadline& deadline, double stop_at);

  // The cell after `cell` on the agent's scattered path, or kNone.
  int next_cell(int agent, int cell) const;
  long collisions() const { return table_.collisions(); }

 private:
  mapf::Path plan(int agent) const;

  const mapf::Instance& instance_;
  const mapf::DistanceTable& distances_;
  const int margin_;
  std::mt19937 rng_;
  CollisionTable table_;
  std::vector<mapf::Path> paths_;
  std::vector<std::unordered_map<int, int>> hints_;
};

}  // namespace lacam3
