// EesQueues implementation; orderings follow the EECBS tie-breaking rules.
#include "node_queues.hpp"

#include <tuple>

namespace eecbs {

bool EesQueues::ByF::operator()(const HLNode* a, const HLNode* b) const {
  return std::make_tuple(a->f(), a->distance_to_go, a->f_hat(), a->h, a->id) <
         std::make_tuple(b->f(), b->distance_to_go, b->f_hat(), b->h, b->id);
}

bool EesQueues::ByFHat::operator()(const HLNode* a, const HLNode* b) const {
  return std::make_tuple(a->f_hat(), a->f(), a->distance_to_go, a->h, a->id) <
         std::make_tuple(b->f_hat(), b->f(), b->distance_to_go, b->h, b->id);
}

bool EesQueues::ByDistance::operator()(const HLNode* a, const HLNode* b) const {
  return std::make_tuple(a->distance_to_go, a->f(), a->f_hat(), a->h, a->id) <
         std::make_tuple(b->distance_to_go, b->f(), b->f_hat(), b->h, b->id);
}

void EesQueues::push(HLNode* node) {
  cleanup_.insert(node);
  open_.insert(node);
  if (focal_f_hat_ >= 0 && node->f_hat() <= w_ * focal_f_hat_) focal_.insert(node);
}

void EesQueues::refresh_focal() {
  const int best = (*open_.begin())->f_hat();
  if (best == focal_f_hat_) return;
  focal_f_hat_ = best;
  focal_.clear();
  const double bound = w_ * best;
  for (HLNode* node : open_) {
    if (node->f_hat() > bound) break;
    focal_.insert(node);
  }
}

void EesQueues::erase(HLNode* node) {
  cleanup_.erase(node);
  open_.erase(node);
  focal_.erase(node);
}

HLNode* EesQueues::select(int& lower_bound) {
  refresh_focal();
  if (min_f() > lower_bound) lower_bound = min_f();
  const double bound = w_ * lower_bound;
  HLNode* chosen = nullptr;
  if (!focal_.empty() && (*focal_.begin())->soc <= bound) {
    chosen = *focal_.begin();
    chosen->chosen_from = ChosenFrom::Focal;
  } else if ((*open_.begin())->soc <= bound) {
    chosen = *open_.begin();
    chosen->chosen_from = ChosenFrom::Open;
  } else {
    chosen = *cleanup_.begin();
    chosen->chosen_from = ChosenFrom::Cleanup;
  }
  erase(chosen);
  return chosen;
}

}  // namespace eecbs
