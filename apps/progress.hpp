// Progress of long work on stderr, shown only when stderr is a terminal.
#pragma once

#include <chrono>
#include <functional>
#include <string>

namespace gyrocal::cli {

class Progress {
 public:
  explicit Progress(std::string label);
  ~Progress();
  void update(double fraction_done);
  void finish();
  std::function<void(double)> callback();
  bool active() const { return active_; }

 private:
  std::string label_;
  bool active_;
  int last_percent_ = -1;
  std::chrono::steady_clock::time_point start_;
};

}  // namespace gyrocal::cli
