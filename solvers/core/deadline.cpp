// Deadline: process CPU clock and budget checks.
#include "deadline.hpp"

#include <ctime>

namespace mapf {

double process_cpu_seconds() {
  timespec now{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &now);
  return static_cast<double>(now.tv_sec) + static_cast<double>(now.tv_nsec) * 1e-9;
}

Deadline::Deadline(double cpu_seconds) : start_(process_cpu_seconds()), limit_(cpu_seconds) {}

double Deadline::elapsed() const { return process_cpu_seconds() - start_; }

bool Deadline::expired() const { return elapsed() >= limit_; }

double Deadline::remaining() const { return limit_ - elapsed(); }

}  // namespace mapf
