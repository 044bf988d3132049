#include "contactd/startup_threads.hpp"

#include <sched.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <system_error>
#include <thread>
#include <vector>

namespace contactd {

int availableCpus() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (sched_getaffinity(0, sizeof(set), &set) == 0) return std::max(1, CPU_COUNT(&set));
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

contact::ForEachTask threadedForEach(int threads) {
  return [threads](int count, const std::function<void(int)>& task) {
    const int workers = std::min(threads, count);
    if (workers <= 1) {
      for (int k = 0; k < count; ++k) task(k);
      return;
    }
    std::vector<std::exception_ptr> errors(count);
    std::atomic<int> next{0};
    auto run = [&] {
      for (int k = next.fetch_add(1); k < count; k = next.fetch_add(1)) {
        try {
          task(k);
        } catch (...) {
          errors[k] = std::current_exception();
        }
      }
    };
    std::vector<std::thread> pool;
    pool.reserve(workers - 1);
    for (int w = 1; w < workers; ++w) {
      try {
        pool.emplace_back(run);
      } catch (const std::system_error&) {
        break;  // the threads started, and this one, take every task
      }
    }
    run();
    for (std::thread& t : pool) t.join();
    for (const std::exception_ptr& e : errors)
      if (e) std::rethrow_exception(e);
  };
}

}  // namespace contactd
