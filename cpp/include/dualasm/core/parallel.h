#pragma once
// The library's one way to run work on several threads: a fixed number of workers for one call,
// the calling thread among them, the first exception rethrown once all have finished.
#include <algorithm>
#include <exception>
#include <string>
#include <thread>
#include <vector>

#include "dualasm/core/errors.h"

namespace dualasm {

/// body(w) for every worker w in [0, workers): w = 0 on the calling thread, the others on
/// threads of their own. Rethrows the first exception a worker threw, after joining them all.
template <typename F>
void for_each_worker(int workers, const F& body) {
  if (workers < 1) throw InputError("workers must be >= 1, got " + std::to_string(workers));
  if (workers == 1) {
    body(0);
    return;
  }
  std::vector<std::exception_ptr> errors(static_cast<std::size_t>(workers));
  const auto guarded = [&](int w) {
    try {
      body(w);
    } catch (...) {
      errors[static_cast<std::size_t>(w)] = std::current_exception();
    }
  };
  std::vector<std::thread> threads;
  threads.reserve(static_cast<std::size_t>(workers - 1));
  for (int w = 1; w < workers; ++w) threads.emplace_back(guarded, w);
  guarded(0);
  for (auto& t : threads) t.join();
  for (auto& e : errors)
    if (e) std::rethrow_exception(e);
}

/// f(i) for every i in [0, n), interleaved over min(workers, n) workers (for_each_worker).
template <typename F>
void parallel_for(int n, int workers, const F& f) {
  if (workers < 1) throw InputError("workers must be >= 1, got " + std::to_string(workers));
  if (n <= 0) return;
  workers = std::min(workers, n);
  for_each_worker(workers, [&](int w) {
    for (int i = w; i < n; i += workers) f(i);
  });
}

}  // namespace dualasm
