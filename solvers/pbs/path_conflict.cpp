// Pairwise path conflict test over the common horizon, then over the longer path's tail.
#include "path_conflict.hpp"

#include <algorithm>

namespace pbs {

bool paths_conflict(const mapf::Path& a, const mapf::Path& b) {
  const std::size_t common = std::min(a.size(), b.size());
  for (std::size_t t = 0; t < common; ++t) {
    if (a[t] == b[t]) return true;
    if (t + 1 < common && a[t] == b[t + 1] && a[t + 1] == b[t]) return true;
  }
  const mapf::Path& longer = a.size() > b.size() ? a : b;
  const mapf::Path& shorter = a.size() > b.size() ? b : a;
  if (shorter.empty()) return false;
  for (std::size_t t = common; t < longer.size(); ++t) {
    if (longer[t] == shorter.back()) return true;
  }
  return false;
}

}  // namespace pbs
