// Deadline: a CPU-time budget measured with the process CPU clock.
#pragma once

namespace mapf {

// Process CPU time in seconds (clock_gettime(CLOCK_PROCESS_CPUTIME_ID)), all threads.
double process_cpu_seconds();

// A CPU-time budget that starts when constructed. Each call reads the clock (about a
// system call), so very hot loops should check every k iterations.
class Deadline {
 public:
  explicit Deadline(double cpu_seconds);

  // CPU seconds used by the process since construction.
  double elapsed() const;
  // True once elapsed() >= the budget.
  bool expired() const;
  // Budget minus elapsed (may be negative).
  double remaining() const;
  double limit() const { return limit_; }

 private:
  double start_;
  double limit_;
};

}  // namespace mapf
