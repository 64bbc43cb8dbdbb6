#include "progress.hpp"

#include <cstdio>
#include <unistd.h>

#include "gyrocal/core/text.hpp"

namespace gyrocal::cli {

Progress::Progress(std::string label)
    : label_(printable(label)), active_(::isatty(STDERR_FILENO) == 1), start_(std::chrono::steady_clock::now()) {}

Progress::~Progress() { finish(); }

void Progress::update(double fraction_done) {
  if (!active_) return;
  const int percent = static_cast<int>(fraction_done * 100.0);
  if (percent == last_percent_) return;
  last_percent_ = percent;
  const double s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  std::fprintf(stderr, "\r%s: %3d %% (%.1f s)", label_.c_str(), percent, s);
  std::fflush(stderr);
}

void Progress::finish() {
  if (active_ && last_percent_ >= 0) std::fprintf(stderr, "\n");
  active_ = false;
}

std::function<void(double)> Progress::callback() {
  return [this](double f) { update(f); };
}

}  // namespace gyrocal::cli
