// MovingAI .map and .scen parsing with clear error messages.
#include "movingai.hpp"

#include <cctype>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <unordered_set>
#include <vector>

namespace mapf {

namespace {

std::string trim_right(const std::string& s) {
  std::size_t end = s.size();
  while (end > 0 && (s[end - 1] == '\r' || s[end - 1] == ' ' || s[end - 1] == '\t' ||
                     s[end - 1] == '\n' || s[end - 1] == '\f' || s[end - 1] == '\v')) {
    --end;
  }
  return s.substr(0, end);
}

std::string trim(const std::string& s) {
  const std::string right = trim_right(s);
  std::size_t begin = 0;
  while (begin < right.size() && (right[begin] == ' ' || right[begin] == '\t')) ++begin;
  return right.substr(begin);
}

std::string file_stem(const std::string& path) {
  const std::size_t slash = path.find_last_of('/');
  std::string base = slash == std::string::npos ? path : path.substr(slash + 1);
  const std::size_t dot = base.find_last_of('.');
  return dot == std::string::npos || dot == 0 ? base : base.substr(0, dot);
}

// Parses a whole string as a base-10 int; false on garbage or overflow.
bool parse_int(const std::string& text, int& value) {
  if (text.empty()) return false;
  try {
    std::size_t used = 0;
    const long parsed = std::stol(text, &used, 10);
    if (used != text.size() || parsed < -2147483647L || parsed > 2147483647L) return false;
    value = static_cast<int>(parsed);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

std::runtime_error map_error(const std::string& name, const std::string& what) {
  return std::runtime_error("map " + name + ": " + what);
}

struct MapHeader {
  int width = -1;
  int height = -1;
};

MapHeader read_map_header(std::istream& in, const std::string& name) {
  MapHeader header;
  std::string line;
  while (std::getline(in, line)) {
    const std::string text = trim(line);
    if (text.empty()) continue;
    std::istringstream words(text);
    std::string key;
    std::string value;
    words >> key >> value;
    for (char& c : key) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
    if (key == "map") return header;
    if (key == "type") continue;
    int number = 0;
    if ((key == "height" || key == "width") && !parse_int(value, number)) {
      throw map_error(name, "bad header line '" + text + "'");
    }
    if (key == "height") {
      header.height = number;
    } else if (key == "width") {
      header.width = number;
    } else {
      throw map_error(name, "unexpected header line '" + text + "'");
    }
  }
  throw map_error(name, "missing 'map' line");
}

bool is_passable(char c) { return c == '.' || c == 'G'; }

// MovingAI's blocked tiles (out of bounds, trees, swamp, water: no MAPF move enters them).
bool is_blocked(char c) { return c == '@' || c == 'O' || c == 'T' || c == 'S' || c == 'W'; }

}  // namespace

Grid parse_map(std::istream& in, const std::string& name) {
  const MapHeader header = read_map_header(in, name);
  if (header.width <= 0 || header.height <= 0) {
    throw map_error(name, "missing or non-positive width/height");
  }
  if (static_cast<long>(header.width) * header.height > 100000000L) {
    throw map_error(name, "map too large");
  }
  std::vector<bool> free_cells(static_cast<std::size_t>(header.width) * header.height);
  std::string line;
  for (int row = 0; row < header.height; ++row) {
    if (!std::getline(in, line)) {
      throw map_error(name, "expected " + std::to_string(header.height) + " rows, found " +
                                std::to_string(row));
    }
    const std::string text = trim_right(line);
    if (static_cast<int>(text.size()) != header.width) {
      throw map_error(name, "row " + std::to_string(row) + " has " + std::to_string(text.size()) +
                                " cells, expected " + std::to_string(header.width));
    }
    for (int col = 0; col < header.width; ++col) {
      const char tile = text[col];
      if (!is_passable(tile) && !is_blocked(tile)) {
        throw map_error(name, "row " + std::to_string(row) + ", col " + std::to_string(col) +
                                  ": unknown tile '" + std::string(1, tile) +
                                  "' (free: .G, blocked: @OTSW)");
      }
      free_cells[static_cast<std::size_t>(row) * header.width + col] = is_passable(tile);
    }
  }
  while (std::getline(in, line)) {
    if (!trim(line).empty()) throw map_error(name, "more rows than the declared height");
  }
  return Grid(header.width, header.height, std::move(free_cells), file_stem(name));
}

Grid load_map(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open map file '" + path + "'");
  return parse_map(in, path);
}

namespace {

std::vector<std::string> split_fields(const std::string& line) {
  std::vector<std::string> fields;
  if (line.find('\t') != std::string::npos) {
    std::string field;
    std::istringstream in(line);
    while (std::getline(in, field, '\t')) fields.push_back(trim(field));
  } else {
    std::istringstream in(line);
    std::string field;
    while (in >> field) fields.push_back(field);
  }
  return fields;
}

struct ScenRow {
  int width, height, sx, sy, gx, gy;
};

ScenRow parse_scen_row(const std::string& text, const std::string& where) {
  const std::vector<std::string> fields = split_fields(text);
  if (fields.size() < 8) {
    throw std::runtime_error(where + ": expected at least 8 fields, found " +
                             std::to_string(fields.size()));
  }
  int values[6] = {0, 0, 0, 0, 0, 0};
  for (int k = 0; k < 6; ++k) {
    if (!parse_int(fields[k + 2], values[k])) {
      throw std::runtime_error(where + ": field " + std::to_string(k + 3) + " '" + fields[k + 2] +
                               "' is not an integer");
    }
  }
  return ScenRow{values[0], values[1], values[2], values[3], values[4], values[5]};
}

int checked_cell(const Grid& grid, int x, int y, const std::string& where,
                 const std::string& what) {
  if (!grid.contains(x, y)) {
    throw std::runtime_error(where + ": " + what + " (" + std::to_string(x) + "," +
                             std::to_string(y) + ") is outside the map");
  }
  const int cell = grid.id(x, y);
  if (!grid.is_free(cell)) {
    throw std::runtime_error(where + ": " + what + " (" + std::to_string(x) + "," +
                             std::to_string(y) + ") is blocked");
  }
  return cell;
}

void add_row(const Grid& grid, const ScenRow& row, const std::string& where, Instance& instance,
             std::unordered_set<int>& starts, std::unordered_set<int>& goals) {
  if (row.width != grid.width() || row.height != grid.height()) {
    throw std::runtime_error(where + ": scenario size " + std::to_string(row.width) + "x" +
                             std::to_string(row.height) + " does not match the map's " +
                             std::to_string(grid.width()) + "x" + std::to_string(grid.height()));
  }
  const int start = checked_cell(grid, row.sx, row.sy, where, "start");
  const int goal = checked_cell(grid, row.gx, row.gy, where, "goal");
  if (!starts.insert(start).second) throw std::runtime_error(where + ": duplicate start");
  if (!goals.insert(goal).second) throw std::runtime_error(where + ": duplicate goal");
  instance.starts.push_back(start);
  instance.goals.push_back(goal);
}

}  // namespace

Instance parse_scen(const Grid& grid, std::istream& in, const std::string& name, int num_agents) {
  if (num_agents < 1) throw std::runtime_error("number of agents must be at least 1");
  Instance instance;
  instance.grid = &grid;
  std::unordered_set<int> starts;
  std::unordered_set<int> goals;
  std::string line;
  int line_number = 0;
  while (instance.num_agents() < num_agents && std::getline(in, line)) {
    ++line_number;
    const std::string text = trim(line);
    if (text.empty()) continue;
    if (text.rfind("version", 0) == 0) continue;
    const std::string where = "scenario " + name + " line " + std::to_string(line_number);
    add_row(grid, parse_scen_row(text, where), where, instance, starts, goals);
  }
  if (instance.num_agents() < num_agents) {
    throw std::runtime_error("scenario " + name + " has " + std::to_string(instance.num_agents()) +
                             " rows, but " + std::to_string(num_agents) + " agents were requested");
  }
  return instance;
}

Instance load_scen(const Grid& grid, const std::string& path, int num_agents) {
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open scenario file '" + path + "'");
  return parse_scen(grid, in, path, num_agents);
}

}  // namespace mapf
