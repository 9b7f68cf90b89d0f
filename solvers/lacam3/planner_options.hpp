// PlannerOptions: every knob of the LaCAM* search, filled from the command line.
#pragma once

namespace lacam3 {

struct PlannerOptions {
  // PIBT with the swap operation (without it LaCAM fails on dense mazes).
  bool swap = true;
  // Monte-Carlo configuration generation: PIBT runs per expansion, best f kept.
  int pibt_runs = 1;
  // Space-utilisation optimisation (SUO): PIBT prefers collision-light paths.
  bool scatter = false;
  // SUO may use paths this much longer than the shortest one.
  int scatter_margin = 10;
  // CPU seconds of LaCAM* improvement after the first solution; negative: until the
  // time limit (or until the search space is exhausted, which proves optimality).
  double improve_time = 0.0;
  // Refinement workers (LNS-style replanning of agent subsets) during improvement.
  int refiners = 0;
  // Threads in total; 1 runs everything in the calling thread (deterministic).
  int threads = 1;
  // Probability of re-inserting the start node when a known configuration is reached.
  double restart_probability = 0.001;
  // After the first solution: probability of expanding a random open node.
  double jump_probability = 0.01;
  // Nodes this deep (timesteps from the start) get no successors.
  int makespan_limit = 1000;
  unsigned seed = 0;
};

}  // namespace lacam3
