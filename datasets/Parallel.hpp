#pragma once
/// The one way keyshape spreads work over cores: contiguous chunks of an index range, one thread per chunk; or, for
/// items of uneven cost (frames, scans), each thread taking the next item as it frees up.

#include <algorithm>
#include <atomic>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>

#include "datasets/Progress.hpp"

namespace keyshape {

/// `requested` threads, or one per core when 0.
inline int ThreadCount(int requested) {
  return requested > 0 ? requested : std::max(1, static_cast<int>(std::thread::hardware_concurrency()));
}

/// Calls body(thread, begin, end) for `threads` contiguous chunks of [0, n) at once; the calling thread takes chunk 0.
template <typename Body>
void ParallelFor(int n, int threads, const Body& body) {
  threads = std::max(1, std::min(threads, n));
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back([&, t] { body(t, n * t / threads, n * (t + 1) / threads); });
  body(0, 0, n / threads);
  for (auto& thread : pool) thread.join();
}

/// Calls body(i) for every i in [0, n) on `threads` threads, each taking the next index as it frees up; progress(done,
/// n) is reported from the calling thread and once at the end. The first exception a body throws stops the others
/// taking new items and is rethrown once all have returned.
template <typename Body>
void ParallelForEach(int n, int threads, const Body& body, const ProgressCallback& progress = {}) {
  std::atomic<int> next{0}, done{0};
  std::mutex lock;
  std::exception_ptr failure;
  ParallelFor(threads, threads, [&](int thread, int, int) {
    for (int i = next++; i < n; i = next++) {
      try {
        body(i);
      } catch (...) {
        const std::lock_guard guard(lock);
        if (!failure) failure = std::current_exception();
        next = n;
      }
      const int finished = ++done;
      if (thread == 0 && progress) progress(finished, n);
    }
  });
  if (failure) std::rethrow_exception(failure);
  if (progress) progress(n, n);
}

}  // namespace keyshape
