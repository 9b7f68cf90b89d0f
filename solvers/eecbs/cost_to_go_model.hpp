// CostToGoModel: EECBS's online-learned inadmissible estimate of the remaining cost.
#pragma once

#include "hl_node.hpp"

namespace eecbs {

// Learns, over all expansions, how much the sum of costs grows and how much the number
// of conflicting pairs shrinks from a node to its best child; estimates a node's cost to
// go as distance_to_go * (mean cost error / (1 - mean distance error)).
class CostToGoModel {
 public:
  explicit CostToGoModel(bool enabled) : enabled_(enabled) {}

  // Sets node.cost_to_go (keeping f <= f^).
  void estimate(HLNode& node) const;
  // Records the one-step error between an expanded node and its best child.
  void learn(const HLNode& parent);

 private:
  bool enabled_;
  double sum_cost_errors_ = 0;
  double sum_distance_errors_ = 0;
  long count_ = 0;
};

}  // namespace eecbs
