// ArgParser: strict parsing of the common contract flags and solver-specific flags.
#include "options.hpp"

#include <cmath>
#include <limits>
#include <sstream>

namespace mapf {

namespace {

std::string strip_dashes(const std::string& name) {
  return name.rfind("--", 0) == 0 ? name.substr(2) : name;
}

bool parse_long(const std::string& text, long& value) {
  if (text.empty() || text[0] == ' ') return false;
  try {
    std::size_t used = 0;
    value = std::stol(text, &used, 10);
    return used == text.size();
  } catch (const std::exception&) {
    return false;
  }
}

bool parse_double(const std::string& text, double& value) {
  if (text.empty() || text[0] == ' ') return false;
  try {
    std::size_t used = 0;
    value = std::stod(text, &used);
    return used == text.size() && std::isfinite(value);
  } catch (const std::exception&) {
    return false;
  }
}

bool parse_bool(const std::string& text, bool& value) {
  if (text == "1" || text == "true") {
    value = true;
  } else if (text == "0" || text == "false") {
    value = false;
  } else {
    return false;
  }
  return true;
}

}  // namespace

ArgParser::ArgParser(std::string program) : program_(std::move(program)) {
  add_string("map", "", "MovingAI .map file (required)");
  add_string("scen", "", "MovingAI .scen file; the first N rows are used (required)");
  add_int("agents", 0, "number of agents N (required)");
  add_double("time-limit", 60.0, "CPU seconds the solver may use");
  add_int("makespan-limit", 1000, "largest timestep a path may reach");
  add_string("seed", "0", "seed for every random choice (unsigned integer)");
  add_string("output", "", "where the JSON result is written (required)");
}

void ArgParser::add(const std::string& name, Kind kind, const std::string& default_value,
                    const std::string& help) {
  const std::string key = strip_dashes(name);
  if (options_.count(key) > 0) throw std::logic_error("option declared twice: --" + key);
  options_[key] = Option{kind, default_value, help, false};
  order_.push_back(key);
}

void ArgParser::add_double(const std::string& name, double default_value, const std::string& help) {
  std::ostringstream text;
  text.precision(17);
  text << default_value;
  add(name, Kind::Double, text.str(), help);
}

void ArgParser::add_int(const std::string& name, int default_value, const std::string& help) {
  add(name, Kind::Int, std::to_string(default_value), help);
}

void ArgParser::add_flag(const std::string& name, bool default_value, const std::string& help) {
  add(name, Kind::Flag, default_value ? "true" : "false", help);
}

void ArgParser::add_string(const std::string& name, const std::string& default_value,
                           const std::string& help) {
  add(name, Kind::String, default_value, help);
}

void ArgParser::set_value(const std::string& name, Option& option, const std::string& value) {
  if (option.seen) throw UsageError("option --" + name + " given more than once");
  long as_long = 0;
  double as_double = 0.0;
  bool as_bool = false;
  const bool good =
      (option.kind == Kind::Int && parse_long(value, as_long) &&
       as_long >= std::numeric_limits<int>::min() && as_long <= std::numeric_limits<int>::max()) ||
      (option.kind == Kind::Double && parse_double(value, as_double)) ||
      (option.kind == Kind::Flag && parse_bool(value, as_bool)) || option.kind == Kind::String;
  if (!good) throw UsageError("bad value '" + value + "' for --" + name);
  option.value = value;
  option.seen = true;
}

CommonOptions ArgParser::parse(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    const std::string arg = argv[i];
    if (arg == "--help" || arg == "-h") {
      help_requested_ = true;
      return CommonOptions{};
    }
    if (arg.rfind("--", 0) != 0 || arg.size() == 2) {
      throw UsageError("unexpected argument '" + arg + "'");
    }
    const std::size_t equals = arg.find('=');
    const std::string name =
        arg.substr(2, equals == std::string::npos ? std::string::npos : equals - 2);
    auto found = options_.find(name);
    if (found == options_.end()) throw UsageError("unknown option --" + name);
    Option& option = found->second;
    if (equals != std::string::npos) {
      set_value(name, option, arg.substr(equals + 1));
    } else if (option.kind == Kind::Flag) {
      set_value(name, option, "true");
    } else if (i + 1 < argc) {
      set_value(name, option, argv[++i]);
    } else {
      throw UsageError("option --" + name + " needs a value");
    }
  }
  return common_options();
}

CommonOptions ArgParser::common_options() const {
  for (const char* required : {"map", "scen", "agents", "output"}) {
    if (!options_.at(required).seen) throw UsageError(std::string("missing --") + required);
  }
  CommonOptions options;
  options.map = get_string("map");
  options.scen = get_string("scen");
  options.output = get_string("output");
  options.agents = get_int("agents");
  options.time_limit = get_double("time-limit");
  options.makespan_limit = get_int("makespan-limit");
  if (options.map.empty() || options.scen.empty() || options.output.empty()) {
    throw UsageError("--map, --scen and --output must not be empty");
  }
  if (options.agents < 1) throw UsageError("--agents must be at least 1");
  if (!(options.time_limit > 0.0)) throw UsageError("--time-limit must be positive");
  if (options.makespan_limit < 1) throw UsageError("--makespan-limit must be at least 1");
  long seed = 0;
  const std::string seed_text = get_string("seed");
  if (!parse_long(seed_text, seed) || seed < 0 ||
      seed > static_cast<long>(std::numeric_limits<unsigned>::max())) {
    throw UsageError("bad value '" + seed_text + "' for --seed (want 0.." +
                     std::to_string(std::numeric_limits<unsigned>::max()) + ")");
  }
  options.seed = static_cast<unsigned>(seed);
  return options;
}

const ArgParser::Option& ArgParser::find(const std::string& name, Kind kind) const {
  auto found = options_.find(strip_dashes(name));
  if (found == options_.end() || found->second.kind != kind) {
    throw std::logic_error("option not declared with this type: --" + strip_dashes(name));
  }
  return found->second;
}

double ArgParser::get_double(const std::string& name) const {
  return std::stod(find(name, Kind::Double).value);
}

int ArgParser::get_int(const std::string& name) const {
  return std::stoi(find(name, Kind::Int).value);
}

bool ArgParser::get_flag(const std::string& name) const {
  bool value = false;
  parse_bool(find(name, Kind::Flag).value, value);
  return value;
}

std::string ArgParser::get_string(const std::string& name) const {
  return find(name, Kind::String).value;
}

std::string ArgParser::usage() const {
  std::ostringstream text;
  text << "usage: " << program_
       << " --map MAP --scen SCEN --agents N --output OUT.json [options]\n";
  for (const std::string& name : order_) {
    const Option& option = options_.at(name);
    text << "  --" << name;
    if (option.kind != Kind::Flag) text << " VALUE";
    text << "  " << option.help << " (default: " << option.value << ")\n";
  }
  return text.str();
}

}  // namespace mapf
