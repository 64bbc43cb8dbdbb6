// How many threads gyrocal's parallel loops use.
#pragma once

#include <algorithm>
#include <thread>

namespace gyrocal {

// asked, or when 0 every hardware thread (at least one).
inline unsigned thread_count(unsigned asked = 0) {
  return asked ? asked : std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace gyrocal
