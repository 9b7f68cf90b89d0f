// WorkerPool: a small fork-join pool for running independent tasks on several threads.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace lacam3 {

// run(count, task) calls task(0..count-1) spread over the helper threads and the caller,
// returning when all are done. With one thread it simply loops in the caller.
class WorkerPool {
 public:
  explicit WorkerPool(int threads);
  ~WorkerPool();
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  void run(int count, const std::function<void(int)>& task);

 private:
  void helper_loop();
  // Takes and runs tasks of the current batch until none is left.
  void drain(std::unique_lock<std::mutex>& lock);

  std::vector<std::thread> helpers_;
  std::mutex mutex_;
  std::condition_variable work_ready_;
  std::condition_variable work_done_;
  const std::function<void(int)>* task_ = nullptr;
  int next_ = 0;
  int count_ = 0;
  int running_ = 0;
  long batch_ = 0;
  bool quit_ = false;
};

}  // namespace lacam3
