// EesQueues: the CLEANUP, OPEN and FOCAL lists of Explicit Estimation Search.
#pragma once

#include <set>

#include "hl_node.hpp"

namespace eecbs {

// CLEANUP orders by f = g + h (admissible), OPEN by f^ = soc + cost_to_go, FOCAL holds
// the OPEN nodes with f^ <= w * min f^ ordered by distance_to_go. Each node is in all
// of its lists or none.
class EesQueues {
 public:
  explicit EesQueues(double suboptimality) : w_(suboptimality) {}

  void push(HLNode* node);
  bool empty() const { return cleanup_.empty(); }
  // Raises `lower_bound` to min f, then picks FOCAL's best if its soc <= w * lower bound,
  // else OPEN's best if within the bound, else CLEANUP's best; removes it from all lists.
  HLNode* select(int& lower_bound);
  int min_f() const { return (*cleanup_.begin())->f(); }

 private:
  struct ByF {
    bool operator()(const HLNode* a, const HLNode* b) const;
  };
  struct ByFHat {
    bool operator()(const HLNode* a, const HLNode* b) const;
  };
  struct ByDistance {
    bool operator()(const HLNode* a, const HLNode* b) const;
  };
  void refresh_focal();
  void erase(HLNode* node);

  double w_;
  std::set<HLNode*, ByF> cleanup_;
  std::set<HLNode*, ByFHat> open_;
  std::set<HLNode*, ByDistance> focal_;
  int focal_f_hat_ = -1;  // the min f^ FOCAL was built for
};

}  // namespace eecbs
