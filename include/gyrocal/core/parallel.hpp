// The one parallel loop of the library, and how many threads it uses.
//
// parallel_for(count, threads, body) calls body(i) once for every i in [0, count), on up to
// `threads` threads (0: every hardware thread), the calling thread among them; with one thread,
// or one index, it is a plain loop on the calling thread. Indices are handed out one at a time,
// so uneven work balances itself. A result never depends on the number of threads as long as
// body(i) writes only what belongs to i and the caller combines the pieces in index order.
//
// The first exception thrown by any body(i) is rethrown on the calling thread once every thread
// has stopped; no index starts after one has thrown.
#pragma once

#include <cstddef>
#include <functional>
#include <utility>

namespace gyrocal {

// asked, or when 0 every hardware thread (at least one).
unsigned thread_count(unsigned asked = 0);

void parallel_for(std::size_t count, unsigned threads, const std::function<void(std::size_t)>& body);

// [first, last) of chunk c when [0, n) is cut into `chunks` nearly equal consecutive pieces.
constexpr std::pair<std::size_t, std::size_t> chunk_bounds(std::size_t n, std::size_t chunks, std::size_t c) {
  return {n * c / chunks, n * (c + 1) / chunks};
}

}  // namespace gyrocal
