// Planner: LaCAM* — depth-first search over configurations with lazy constraint trees,
// PIBT as successor generator, and anytime improvement after the first solution.
#pragma once

#include <atomic>
#include <deque>
#include <future>
#include <list>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <unordered_map>
#include <vector>

#include "config_cost.hpp"
#include "deadline.hpp"
#include "distance_table.hpp"
#include "hnode.hpp"
#include "instance.hpp"
#include "pibt.hpp"
#include "planner_options.hpp"
#include "scatter.hpp"
#include "worker_pool.hpp"

namespace lacam3 {

using Plan = std::vector<mapf::Config>;

// What the search ended with.
struct SearchOutcome {
  Plan solution;              // configurations from start to goal; empty when none found
  Plan closest;               // to the node nearest the goal, when no solution was found
  bool exhausted = false;     // no open node left: no (better) solution within the bounds
  bool depth_pruned = false;  // some node hit the makespan limit
  double first_solution_seconds = -1.0;
  std::map<std::string, long> counters;
};

class Planner {
 public:
  Planner(const mapf::Instance& instance, const mapf::DistanceTable& distances,
          const PlannerOptions& options, const mapf::Deadline& deadline);
  ~Planner();
  Planner(const Planner&) = delete;
  Planner& operator=(const Planner&) = delete;

  SearchOutcome solve();

 private:
  struct ConfigPtrHash {
    std::size_t operator()(const mapf::Config* c) const { return ConfigHasher()(*c); }
  };
  struct ConfigPtrEqual {
    bool operator()(const mapf::Config* a, const mapf::Config* b) const { return *a == *b; }
  };

  void prepare();
  // One iteration of the search loop; false when the loop must stop.
  bool step();
  HNode* pick_node();
  void drop(HNode* node);
  void on_first_solution(HNode* node);
  bool improvement_over() const;
  HNode* find(const mapf::Config& config) const;
  HNode* create_node(const mapf::Config& config, HNode* parent);
  bool generate(const HNode& node, const LNode& constraint, mapf::Config& out);
  void rewrite(HNode* from, HNode* to);
  Plan backtrack(const HNode* node) const;
  Plan fewest_steps(const HNode* node) const;
  void apply_plan(const Plan& plan);
  void after_goal_update();
  void refine_inline();
  void launch_refiner();
  void poll_refiners();
  void finish_refiners();
  bool refiners_should_stop() const;
  SearchOutcome outcome() const;

  const mapf::Instance& instance_;
  const mapf::DistanceTable& distances_;
  const PlannerOptions options_;
  const mapf::Deadline& deadline_;
  std::mt19937 rng_;
  std::uniform_real_distribution<double> unit_{0.0, 1.0};

  std::unique_ptr<Scatter> scatter_;
  std::vector<std::unique_ptr<Pibt>> pibts_;
  std::unique_ptr<WorkerPool> pool_;

  std::vector<std::unique_ptr<HNode>> nodes_;
  std::unordered_map<const mapf::Config*, HNode*, ConfigPtrHash, ConfigPtrEqual> explored_;
  std::deque<HNode*> open_;
  HNode* start_ = nullptr;
  HNode* goal_ = nullptr;
  HNode* closest_ = nullptr;
  int last_goal_g_ = 0;
  double first_solution_seconds_ = -1.0;
  bool depth_pruned_ = false;

  std::list<std::future<Plan>> refiners_;
  std::atomic<bool> cancel_refiners_{false};
  unsigned refiner_seed_ = 0;

  struct Counters {
    long iterations = 0;
    long constraints = 0;
    long pibt_calls = 0;
    long pibt_failures = 0;
    long known_reached = 0;
    long restarts = 0;
    long goal_updates = 0;
    long refinements = 0;
    long initial_loss = -1;
  } counters_;
};

}  // namespace lacam3
