// RateLog: columns by name, and the file lines of its rows.
#include <algorithm>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/log/log.hpp"

namespace gyrocal {

int RateLog::index(std::string_view name) const {
  for (std::size_t i = 0; i < names.size(); ++i)
    if (names[i] == name) return static_cast<int>(i);
  return -1;
}

const std::vector<double>& RateLog::column(std::string_view name) const {
  const int i = index(name);
  if (i < 0) throw_at(source, 0, "the log has no column '" + std::string(name) + "'");
  return columns[static_cast<std::size_t>(i)];
}

std::vector<double>& RateLog::column(std::string_view name) {
  return const_cast<std::vector<double>&>(static_cast<const RateLog&>(*this).column(name));
}

const std::vector<double>& RateLog::raw_dps(int axis) const {
  static const char* const names[] = {"gx", "gy", "gz"};
  return column(names[axis]);
}

const std::vector<double>& RateLog::true_dps(int axis) const {
  static const char* const names[] = {"wx", "wy", "wz"};
  return column(names[axis]);
}

std::size_t RateLog::line_of(std::size_t row) const {
  if (line_marks.empty()) return 0;
  auto it = std::upper_bound(line_marks.begin(), line_marks.end(), row,
                             [](std::size_t r, const auto& mark) { return r < mark.first; });
  if (it == line_marks.begin()) return 0;
  --it;
  return it->second + (row - it->first);
}

void LogReadOptions::validate() const {
  if (!(gyro_lsb_per_dps >= 0 && std::isfinite(gyro_lsb_per_dps)))
    throw_usage(
        fmt::format("--lsb-per-dps: expected the gyro's sensitivity, > 0 LSB/(deg/s), not {:g}", gyro_lsb_per_dps));
  if (!(accel_lsb_per_g >= 0 && std::isfinite(accel_lsb_per_g)))
    throw_usage(fmt::format("--accel-lsb-per-g: expected the accelerometer's sensitivity, > 0 LSB/g, not {:g}",
                            accel_lsb_per_g));
  if (!(start_s >= 0 && std::isfinite(start_s)))
    throw_usage(fmt::format("--start-s: expected 0 or more seconds after the first sample, not {:g}", start_s));
  if (!(end_s > start_s))
    throw_usage(fmt::format("--end-s: expected more seconds than --start-s ({:g}), not {:g}", start_s, end_s));
  if (!(rate_hz >= 0 && rate_hz <= 1e6))
    throw_usage(
        fmt::format("--rate-hz: expected the log's sample rate, more than 0 and at most 1e6 Hz, not {:g}", rate_hz));
  if (!(gyro_dps_per_unit >= 0 && std::isfinite(gyro_dps_per_unit)))
    throw_usage("the gyro's unit must scale by a finite number > 0 deg/s per unit");
  if (gyro_dps_per_unit != 0 && gyro_lsb_per_dps != 0)
    throw_usage("--gyro-unit and --lsb-per-dps both say what gx, gy, gz are in; give one");
  if (!(temp_lsb_per_c >= 0 && std::isfinite(temp_lsb_per_c)))
    throw_usage(fmt::format("--temp-lsb-per-c: expected the temperature sensor's counts per deg C, > 0, not {:g}",
                            temp_lsb_per_c));
  if (!std::isfinite(temp_offset_c) || (temp_offset_c != 0 && temp_lsb_per_c == 0))
    throw_usage("--temp-offset-c goes with --temp-lsb-per-c (temp read as counts), as a finite number of deg C");
  if (columns.empty()) return;  // a header row's names are checked when it is read
  std::vector<std::string> seen;
  for (const std::string& c : columns) {
    if (c.empty()) throw_usage("--columns: a column has no name");
    if (std::find(seen.begin(), seen.end(), c) != seen.end()) throw_usage("--columns: '" + c + "' is named twice");
    seen.push_back(c);
  }
  const auto has = [&](const char* n) { return std::find(seen.begin(), seen.end(), n) != seen.end(); };
  if (!has("gx") || !has("gy") || !has("gz")) throw_usage("--columns: name the gyro's columns gx, gy and gz");
  if (!has("t") && rate_hz == 0) throw_usage("--columns: name a t column (s), or give --rate-hz");
}

void ChannelCheck::add(const RateLog& block) {
  if (channels_.empty())
    for (const char* name : {"gx", "gy", "gz", "ax", "ay", "az"})
      if (block.has(name)) channels_.push_back({name, name[0] == 'a'});
  for (Channel& c : channels_) {
    if (!block.has(c.name)) continue;
    for (double v : block.column(c.name)) {
      if (v < c.low) {
        c.low = v;
        c.at_low = 0;
      }
      if (v > c.high) {
        c.high = v;
        c.at_high = 0;
      }
      c.at_low += v == c.low ? 1 : 0;
      c.at_high += v == c.high ? 1 : 0;
    }
    c.n += block.rows();
  }
}

std::vector<std::string> ChannelCheck::warnings(const std::string& source) const {
  std::vector<std::string> w;
  for (const Channel& c : channels_) {
    if (c.n == 0) continue;
    const char* unit = c.accel ? "m/s^2" : "deg/s";
    const double limit = c.accel ? kMaxAccelMps2 : kMaxGyroDps;
    const double extreme = std::max(std::abs(c.low), std::abs(c.high));
    if (c.n >= 10 && c.low == c.high) {
      w.push_back(
          fmt::format("{}: warning: {} is {:g} {} on every one of its {} samples: no sensor's output is "
                      "constant (a stuck channel, or a placeholder in the log)",
                      source, c.name, c.low, unit, c.n));
    } else if (extreme > limit) {
      w.push_back(fmt::format(
          "{}: warning: {} reaches {:g} {}, beyond any MEMS {}'s range (+-{:g} {} at the widest): "
          "{}",
          source, c.name, extreme, unit, c.accel ? "accelerometer" : "gyro", limit, unit,
          c.accel ? "counts read as m/s^2? (--accel-lsb-per-g)" : "rad/s read as deg/s, or counts? (--lsb-per-dps)"));
    } else {
      // Saturated: many samples at the extreme value, far from zero (not a quantised still sensor).
      const double floor = c.accel ? 2 * 9.80665 : 100;
      for (const auto& [value, count] : {std::pair{c.high, c.at_high}, std::pair{c.low, c.at_low}})
        if (std::abs(value) >= floor && count >= std::max<std::size_t>(5, c.n / 1000))
          w.push_back(
              fmt::format("{}: warning: {} sits at {:g} {} on {} samples: saturated (the sensor's range "
                          "exceeded there; those samples are wrong)",
                          source, c.name, value, unit, count));
    }
  }
  return w;
}

bool TimeWindow::keep(RateLog& block) {
  const std::vector<double>& t = block.t_s();
  if (t.empty()) return true;
  if (std::isnan(t0_)) t0_ = t.front();
  last_t_ = t.back();
  if (all()) {
    kept_ += t.size();
    return true;
  }
  const double from = t0_ + start_s_, to = t0_ + end_s_;
  const std::size_t first = static_cast<std::size_t>(std::lower_bound(t.begin(), t.end(), from) - t.begin());
  const std::size_t last = static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), to) - t.begin());
  const bool more = last == t.size();
  if (first == 0 && last == t.size()) {
    kept_ += t.size();
    return more;
  }
  std::vector<std::pair<std::size_t, std::size_t>> marks;
  for (std::size_t r = first; r < last; ++r) {
    const std::size_t line = block.line_of(r);
    if (!block.line_marks.empty() && (marks.empty() || line != marks.back().second + (r - first - marks.back().first)))
      marks.emplace_back(r - first, line);
  }
  for (auto& c : block.columns) {
    if (first > 0) std::copy(c.begin() + static_cast<long>(first), c.begin() + static_cast<long>(last), c.begin());
    c.resize(last > first ? last - first : 0);
  }
  block.line_marks = std::move(marks);
  kept_ += last > first ? last - first : 0;
  return more;
}

void TimeWindow::check_kept(const std::string& source) const {
  if (kept_ > 0 || std::isnan(t0_)) return;
  throw_at(
      source, 0,
      fmt::format("no rows from {:g} s to {:g} s after the first sample (--start-s, --end-s): the log spans {:g} s",
                  start_s_, end_s_, last_t_ - t0_));
}

void RateLog::add_column(std::string name, std::vector<double> values) {
  names.push_back(std::move(name));
  columns.push_back(std::move(values));
}

}  // namespace gyrocal
