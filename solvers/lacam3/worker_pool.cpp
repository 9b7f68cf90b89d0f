// WorkerPool: helper threads wait for a batch, take task indices under a lock, run them.
#include "worker_pool.hpp"

namespace lacam3 {

WorkerPool::WorkerPool(int threads) {
  for (int k = 1; k < threads; ++k) helpers_.emplace_back([this] { helper_loop(); });
}

WorkerPool::~WorkerPool() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    quit_ = true;
  }
  work_ready_.notify_all();
  for (std::thread& helper : helpers_) helper.join();
}

void WorkerPool::drain(std::unique_lock<std::mutex>& lock) {
  while (next_ < count_) {
    const int index = next_++;
    ++running_;
    lock.unlock();
    (*task_)(index);
    lock.lock();
    --running_;
  }
  if (running_ == 0) work_done_.notify_all();
}

void WorkerPool::helper_loop() {
  std::unique_lock<std::mutex> lock(mutex_);
  long seen = 0;
  while (true) {
    work_ready_.wait(lock, [&] { return quit_ || batch_ != seen; });
    if (quit_) return;
    seen = batch_;
    drain(lock);
  }
}

void WorkerPool::run(int count, const std::function<void(int)>& task) {
  if (helpers_.empty()) {
    for (int k = 0; k < count; ++k) task(k);
    return;
  }
  std::unique_lock<std::mutex> lock(mutex_);
  task_ = &task;
  next_ = 0;
  count_ = count;
  ++batch_;
  work_ready_.notify_all();
  drain(lock);
  work_done_.wait(lock, [&] { return next_ >= count_ && running_ == 0; });
  task_ = nullptr;
}

}  // namespace lacam3
