// Weighted vertex cover: components, exact branch and bound, greedy matching bound.
#include "vertex_cover.hpp"

#include <algorithm>
#include <limits>
#include <numeric>

namespace eecbs {

namespace {

struct Component {
  std::vector<int> weights;  // k x k
  int k;
  int at(int i, int j) const { return weights[i * k + j]; }
};

void branch(const Component& g, std::vector<int>& x, int i, int sum, int& best) {
  if (sum >= best) return;
  if (i == g.k) {
    best = sum;
    return;
  }
  int need = 0;  // smallest value covering the edges to already-assigned vertices
  int range = 0;
  for (int j = 0; j < g.k; ++j) {
    if (j < i) need = std::max(need, g.at(i, j) - x[j]);
    range = std::max(range, g.at(i, j));
  }
  for (int v = need; v <= range; ++v) {
    x[i] = v;
    branch(g, x, i + 1, sum + v, best);
  }
}

int exact_cover(const Component& g) {
  std::vector<int> x(g.k, 0);
  int best = std::numeric_limits<int>::max();
  branch(g, x, 0, 0, best);
  return best;
}

int greedy_matching(const Component& g) {
  std::vector<bool> used(g.k, false);
  int total = 0;
  while (true) {
    int best = 0, bi = -1, bj = -1;
    for (int i = 0; i < g.k; ++i) {
      if (used[i]) continue;
      for (int j = i + 1; j < g.k; ++j) {
        if (!used[j] && g.at(i, j) > best) {
          best = g.at(i, j);
          bi = i;
          bj = j;
        }
      }
    }
    if (bi < 0) return total;
    used[bi] = used[bj] = true;
    total += best;
  }
}

}  // namespace

int weighted_vertex_cover(const std::vector<int>& w, int n, int exact_limit) {
  std::vector<bool> done(n, false);
  int total = 0;
  for (int s = 0; s < n; ++s) {
    if (done[s]) continue;
    std::vector<int> members{s};
    done[s] = true;
    for (size_t q = 0; q < members.size(); ++q) {
      for (int v = 0; v < n; ++v) {
        if (!done[v] && w[members[q] * n + v] > 0) {
          done[v] = true;
          members.push_back(v);
        }
      }
    }
    const int k = static_cast<int>(members.size());
    if (k == 1) continue;
    Component g{std::vector<int>(k * k), k};
    for (int i = 0; i < k; ++i) {
      for (int j = 0; j < k; ++j) g.weights[i * k + j] = w[members[i] * n + members[j]];
    }
    if (k == 2) {
      total += g.at(0, 1);
    } else {
      total += k <= exact_limit ? exact_cover(g) : greedy_matching(g);
    }
  }
  return total;
}

}  // namespace eecbs
