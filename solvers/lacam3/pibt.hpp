// Pibt: PIBT with the swap operation, LaCAM's configuration generator.
#pragma once

#include <array>
#include <random>
#include <vector>

#include "config_cost.hpp"
#include "distance_table.hpp"
#include "instance.hpp"
#include "paths.hpp"
#include "scatter.hpp"

namespace lacam3 {

class Pibt {
 public:
  // `scatter` may be null (no space-utilisation hints).
  Pibt(const mapf::Instance& instance, const mapf::DistanceTable& distances, unsigned seed,
       bool use_swap, const Scatter* scatter);

  // Completes `to` (kNone = undecided, other entries are constraints) into a successor of
  // `from`, planning agents in `order`. False when the constraints are inconsistent or a
  // top-level agent cannot move; `to` is then garbage.
  bool generate(const mapf::Config& from, mapf::Config& to, const std::vector<int>& order);

 private:
  bool reserve_constraints(const mapf::Config& from, const mapf::Config& to);
  void clear_reservations(const mapf::Config& from, const mapf::Config& to);
  bool plan(int agent, const mapf::Config& from, mapf::Config& to);
  int sort_candidates(int agent, const mapf::Config& from);
  int swap_partner(int agent, const mapf::Config& from, const mapf::Config& to) const;
  bool swap_required(int pusher, int puller, int pusher_cell, int puller_cell) const;
  bool swap_possible(int pusher_cell, int puller_cell) const;
  // Free neighbours of `cell` other than `came_from` and dead ends parked on by agents
  // at their goals; `last` receives one of them.
  int open_exits(int cell, int came_from, int& last) const;

  const mapf::Instance& instance_;
  const mapf::DistanceTable& distances_;
  const Scatter* scatter_;
  std::mt19937 rng_;
  std::uniform_real_distribution<float> tie_dist_{0.0f, 1.0f};
  bool use_swap_;
  std::vector<int> occupied_now_;   // cell -> agent at `from`
  std::vector<int> occupied_next_;  // cell -> agent reserving it in `to`
  std::vector<std::array<int, 5>> candidates_;
  std::vector<float> tie_breakers_;  // cell -> random tie-breaker
};

}  // namespace lacam3
