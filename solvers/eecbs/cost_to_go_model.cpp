// CostToGoModel implementation.
#include "cost_to_go_model.hpp"

#include <algorithm>

namespace eecbs {

void CostToGoModel::estimate(HLNode& node) const {
  node.cost_to_go = 0;
  if (enabled_ && count_ > 0) {
    const double per_conflict = count_ <= sum_distance_errors_
                                    ? sum_cost_errors_ / count_ * 10
                                    : sum_cost_errors_ / (count_ - sum_distance_errors_);
    node.cost_to_go = std::max(0, static_cast<int>(node.distance_to_go * per_conflict));
  }
  if (node.f() > node.f_hat()) node.cost_to_go += node.f() - node.f_hat();
}

void CostToGoModel::learn(const HLNode& parent) {
  if (!enabled_ || parent.children.empty()) return;
  const HLNode* best = parent.children.front();
  for (const HLNode* child : parent.children) {
    if (child->f_hat() < best->f_hat() ||
        (child->f_hat() == best->f_hat() && child->distance_to_go < best->distance_to_go)) {
      best = child;
    }
  }
  sum_distance_errors_ += 1 + best->distance_to_go - parent.distance_to_go;
  sum_cost_errors_ += best->soc - parent.soc;
  ++count_;
}

}  // namespace eecbs
