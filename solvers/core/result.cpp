// Status names as spelled in the output contract.
#include "result.hpp"

namespace mapf {

std::string status_name(Status status) {
  switch (status) {
    case Status::Solved:
      return "solved";
    case Status::Timeout:
      return "timeout";
    case Status::NoSolution:
      return "no_solution";
    case Status::MakespanLimit:
      return "makespan_limit";
    case Status::Error:
      return "error";
  }
  return "error";
}

}  // namespace mapf
