#pragma once
/// The one way keyshape spreads work over cores: contiguous chunks of an index range, one thread per chunk.

#include <algorithm>
#include <thread>
#include <vector>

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

}  // namespace keyshape
