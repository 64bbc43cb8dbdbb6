// The samples of every binary reader into blocks in gyrocal's units, and the loop, errors and end
// the readers share.
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/axis.hpp"
#include "gyrocal/core/error.hpp"
#include "gyrocal/core/units.hpp"
#include "gyrocal/log/timing.hpp"

#include "binary_internal.hpp"

namespace gyrocal::internal {

std::vector<std::string> StreamColumns::names() const {
  std::vector<std::string> n = {"t", "gx", "gy", "gz"};
  if (accel) n.insert(n.end(), {"ax", "ay", "az"});
  if (temp) n.emplace_back("temp");
  return n;
}

void SampleSink::begin(RateLog& block, const std::vector<std::string>& names, bool append) {
  block_ = &block;
  if (append && block.names == names && block.columns.size() == names.size()) {
    first_row_ = block.rows();
    return;
  }
  block.source = path_;
  block.names = names;
  block.columns.resize(names.size());
  for (auto& c : block.columns) {
    c.clear();
    c.reserve(kBlockRows);
  }
  block.line_marks.clear();
  first_row_ = 0;
}

void SampleSink::add(double t_s,
                     const double gyro_rad_s[3],
                     const double* accel_m_s2,
                     double temp_c,
                     const std::function<std::string()>& where) {
  auto refuse = [&](const std::string& what) { throw Error(fmt::format("{}: {}: {}", path_, where(), what)); };
  if (!std::isfinite(t_s)) refuse("the time is not a finite number");
  if (!(t_s > last_t_)) refuse(time_goes_back(t_s, last_t_, "the sensor's time"));
  constexpr double kDegPerRad = 180.0 / kPi;
  auto& c = block_->columns;
  c[0].push_back(t_s);
  for (int i = 0; i < 3; ++i) {
    const double dps = gyro_rad_s[i] * kDegPerRad;  // finite rad/s can overflow as deg/s
    if (!std::isfinite(dps))
      refuse(fmt::format("g{}: expected a finite rate, found {} rad/s", axis_letter(i), gyro_rad_s[i]));
    c[static_cast<std::size_t>(1 + i)].push_back(dps);
  }
  std::size_t k = 4;
  if (columns_.accel) {
    for (int i = 0; i < 3; ++i) {
      const double a = accel_m_s2 ? accel_m_s2[i] : NAN;
      if (!std::isfinite(a)) refuse(fmt::format("a{}: expected a finite specific force, found {}", axis_letter(i), a));
      c[k++].push_back(a);
    }
  }
  if (columns_.temp) {
    if (!std::isfinite(temp_c)) refuse(fmt::format("temp: expected a finite temperature, found {}", temp_c));
    c[k++].push_back(temp_c);
  }
  last_t_ = t_s;
  ++total_;
}

void SinkStream::finish() {
  if (sink_.total() == 0) throw Error(fmt::format("{}: the topic has no messages in {}", path_, words_.searched));
  notify(options_, fmt::format("{}: read {} Imu messages", path_, sink_.total()));
}

void FileReader::warn_cut(std::optional<std::uint64_t> at, const std::string& what) const {
  notify(options(), fmt::format("{}: warning: the {} ends at byte offset {} inside {}{} (a recording cut short): read "
                                "up to the last whole {}",
                                path(), words().container, file_.size(), what,
                                at ? fmt::format(" that starts at byte offset {}", *at) : std::string(), words().unit));
}

}  // namespace gyrocal::internal
