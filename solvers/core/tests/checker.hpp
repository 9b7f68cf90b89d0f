// Checker: the tiny assertion counter shared by the solvers' component tests.
#pragma once

#include <iostream>
#include <string>

namespace mapf {

// Counts checks; prints one line per failed one; finish() gives the exit code.
class Checker {
 public:
  void expect(bool condition, const std::string& what) {
    ++checks_;
    if (!condition) {
      ++failures_;
      std::cout << "FAIL: " << what << "\n";
    }
  }
  int finish() const {
    std::cout << checks_ - failures_ << "/" << checks_ << " checks passed\n";
    return failures_ == 0 ? 0 : 1;
  }

 private:
  int checks_ = 0;
  int failures_ = 0;
};

}  // namespace mapf
