// Grid: construction and neighbour precomputation.
#include "grid.hpp"

#include <cstdlib>
#include <stdexcept>
#include <utility>

namespace mapf {

Grid::Grid(int width, int height, std::vector<bool> free_cells, std::string name)
    : width_(width),
      height_(height),
      num_free_(0),
      name_(std::move(name)),
      free_(std::move(free_cells)) {
  if (width <= 0 || height <= 0) {
    throw std::runtime_error("grid must have positive width and height");
  }
  if (static_cast<long>(free_.size()) != static_cast<long>(width) * height) {
    throw std::runtime_error("grid cell count does not match width * height");
  }
  neighbors_.resize(free_.size());
  for (int cell = 0; cell < size(); ++cell) {
    if (!free_[cell]) continue;
    ++num_free_;
    const int cx = x(cell);
    const int cy = y(cell);
    const int dx[4] = {0, 1, 0, -1};
    const int dy[4] = {-1, 0, 1, 0};
    for (int k = 0; k < 4; ++k) {
      const int nx = cx + dx[k];
      const int ny = cy + dy[k];
      if (contains(nx, ny) && free_[id(nx, ny)]) neighbors_[cell].push_back(id(nx, ny));
    }
  }
}

bool Grid::is_free(int id) const { return id >= 0 && id < size() && free_[id]; }

bool Grid::contains(int x, int y) const { return x >= 0 && x < width_ && y >= 0 && y < height_; }

bool Grid::adjacent_or_same(int a, int b) const {
  return std::abs(x(a) - x(b)) + std::abs(y(a) - y(b)) <= 1;
}

}  // namespace mapf
