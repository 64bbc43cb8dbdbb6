// The lines of a serial stream, read into samples (include/gyrocal/acquire/lines.hpp).
#include "gyrocal/acquire/lines.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <fmt/format.h>

#include "gyrocal/core/error.hpp"
#include "gyrocal/core/text.hpp"
#include "gyrocal/core/units.hpp"

namespace gyrocal {

namespace {

constexpr double kDegPerRad = 180.0 / kPi;
constexpr std::string_view kStreamTag = "# gyrocal-stream/";

std::string_view trim(std::string_view s) {
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.front())) != 0) s.remove_prefix(1);
  while (!s.empty() && std::isspace(static_cast<unsigned char>(s.back())) != 0) s.remove_suffix(1);
  return s;
}

std::string lower(std::string_view s) {
  std::string out(s);
  std::transform(out.begin(), out.end(), out.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return out;
}

// The tokens of s between any of the separators, blanks around each removed; empty tokens are kept
// for ',' (a missing field) and dropped for blanks.
std::vector<std::string_view> tokens(std::string_view s, std::string_view separators) {
  std::vector<std::string_view> out;
  std::size_t from = 0;
  const bool keep_empty = separators.find(',') != std::string_view::npos;
  for (std::size_t i = 0; i <= s.size(); ++i) {
    if (i < s.size() && separators.find(s[i]) == std::string_view::npos) continue;
    const std::string_view t = trim(s.substr(from, i - from));
    if (keep_empty || !t.empty()) out.push_back(t);
    from = i + 1;
  }
  return out;
}

bool all_numbers(const std::vector<std::string_view>& t) {
  return !t.empty() && std::all_of(t.begin(), t.end(), [](std::string_view v) { return parse_finite(v).has_value(); });
}

bool integer(std::string_view v) {
  if (!v.empty() && (v.front() == '-' || v.front() == '+')) v.remove_prefix(1);
  return !v.empty() && std::all_of(v.begin(), v.end(), [](char c) { return c >= '0' && c <= '9'; });
}

bool starts_like_data(std::string_view line) {
  const char c = line.empty() ? ' ' : line.front();
  return (c >= '0' && c <= '9') || c == '-' || c == '+' || c == '.';
}

// The format a first line of data shows, or automatic when it shows none.
StreamFormat detect(std::string_view line, bool have_columns) {
  if (line.substr(0, kStreamTag.size()) == kStreamTag) return StreamFormat::gyrocal;
  if (line.substr(0, 4) == "a/g:") return StreamFormat::i2cdevlib;
  const std::string l = lower(line);
  if (l.find('[') != std::string::npos && l.find(']') != std::string::npos && l.find('(') != std::string::npos &&
      l.find("gyr") != std::string::npos)
    return StreamFormat::sparkfun;
  if (l.find("gyrox") != std::string::npos && l.find(':') != std::string::npos) return StreamFormat::adafruit;
  const std::vector<std::string_view> t = tokens(line, ",");
  if (t.size() >= 3 && std::find(t.begin(), t.end(), "gx") != t.end()) return StreamFormat::csv;
  if (all_numbers(t)) {
    if (have_columns) return StreamFormat::csv;
    if (t.size() == 6 && std::all_of(t.begin(), t.end(), integer)) return StreamFormat::tomisuarez;
  }
  return StreamFormat::automatic;
}

double number(std::string_view v, bool& ok) {
  const std::optional<double> x = parse_finite(v);
  ok = ok && x.has_value();
  return x.value_or(0);
}

}  // namespace

void LineOptions::validate() const {
  const auto check = [](double v, const char* flag) {
    if (!(v >= 0) || !std::isfinite(v)) throw_usage(fmt::format("{} must be a positive number", flag));
  };
  check(lsb_per_dps, "--lsb-per-dps (LSB/(deg/s))");
  check(accel_lsb_per_g, "--accel-lsb-per-g (LSB/g)");
  check(temp_lsb_per_c, "--temp-lsb-per-c (LSB/C)");
  if (!std::isfinite(temp_offset_c)) throw_usage("--temp-offset-c (deg C) must be a number");
  for (const std::string& c : columns)
    if (c != "t" && c != "gx" && c != "gy" && c != "gz" && c != "ax" && c != "ay" && c != "az" && c != "temp" &&
        c != "-")
      throw_usage(
          fmt::format("--columns: unknown column '{}': expected t, gx, gy, gz, ax, ay, az, temp or - (a "
                      "column to skip)",
                      printable(c)));
  if (!columns.empty() && std::count(columns.begin(), columns.end(), std::string("gx")) != 1)
    throw_usage("--columns must name gx, gy and gz once each");
}

LineParser::LineParser(LineOptions options) : o_(std::move(options)), format_(o_.format) {
  o_.validate();
  columns_ = o_.columns;
  if (format_ == StreamFormat::i2cdevlib || format_ == StreamFormat::tomisuarez) need_counts_scales(format_);
}

// The scales a format in counts needs; the check every counts line makes, its message built only
// when it fails.
void LineParser::need_counts_scales(StreamFormat f) const {
  if (o_.lsb_per_dps > 0 && o_.accel_lsb_per_g > 0) return;
  const std::string what = f == StreamFormat::gyrocal ? "gyrocal stream" : std::string(kStreamFormats.name(f));
  throw_usage(
      fmt::format("the {} lines are raw counts: give --lsb-per-dps and --accel-lsb-per-g (131 and 16384 "
                  "for an MPU-6050 at +-250 deg/s and +-2 g)",
                  what));
}

void LineParser::banner(std::string_view line) {
  ++banners_;
  // A sketch's declared rate: "Fs: 100" or "Fs,100".
  const std::string l = lower(line);
  if (l.rfind("fs", 0) == 0 && l.size() > 3 && (l[2] == ':' || l[2] == ',')) {
    if (const std::optional<double> hz = parse_finite(trim(std::string_view(l).substr(3))); hz && *hz > 0) {
      declared_rate_hz_ = *hz;
      declarations_.push_back(fmt::format("the sketch declared Fs {:g} Hz", *hz));
    }
  }
}

LineKind LineParser::parse(std::string_view line, LiveSample& out) {
  line = trim(line);
  if (line.empty()) {
    ++banners_;
    return LineKind::banner;
  }
  if (format_ == StreamFormat::automatic) {
    const StreamFormat f = detect(line, !o_.columns.empty());
    if (f == StreamFormat::automatic) {
      if (all_numbers(tokens(line, ","))) ++unnamed_;
      banner(line);
      return LineKind::banner;
    }
    if (f == StreamFormat::i2cdevlib || f == StreamFormat::tomisuarez) need_counts_scales(f);
    format_ = f;
  }
  out = LiveSample{};
  LineKind k = parse_as(format_, line, out);
  // A number its unit's scale takes beyond a double (1e308 rad/s) is no sample either.
  if (k == LineKind::sample &&
      (!out.gyro_dps.allFinite() || !out.accel_mps2.allFinite() || std::isinf(out.temp_c) || std::isinf(out.t_s)))
    k = LineKind::corrupt;
  if (k == LineKind::banner) banner(line);
  if (k == LineKind::corrupt) ++corrupt_;
  return k;
}

LineKind LineParser::parse_as(StreamFormat f, std::string_view line, LiveSample& out) {
  bool ok = true;
  switch (f) {
    case StreamFormat::gyrocal:
      if (line.front() == '#') return gyrocal_header(line);
      return counts_line(line, ',', true, out);
    case StreamFormat::csv:
      return csv_line(line, out);
    case StreamFormat::i2cdevlib:
      if (line.substr(0, 4) != "a/g:") return LineKind::banner;
      return counts_line(line.substr(4), '\t', false, out);
    case StreamFormat::tomisuarez:
      return starts_like_data(line) ? counts_line(line, ',', false, out) : LineKind::banner;
    case StreamFormat::adafruit: {
      std::string joined(line);
      for (std::size_t at = joined.find(": "); at != std::string::npos; at = joined.find(": ", at))
        joined.erase(at + 1, 1);
      int gyro = 0;
      for (std::string_view t : tokens(joined, ", \t")) {
        const std::size_t colon = t.find(':');
        if (colon == std::string_view::npos) continue;
        const std::string key = lower(trim(t.substr(0, colon)));
        const std::string_view value = trim(t.substr(colon + 1));
        const int axis = key.size() == 5 || key.size() == 6 ? key.back() - 'x' : -1;
        if (key.rfind("gyro", 0) == 0 && key.size() == 5 && axis >= 0 && axis < 3) {
          out.gyro_dps[axis] = number(value, ok) * kDegPerRad;
          ++gyro;
        } else if (key.rfind("accel", 0) == 0 && key.size() == 6 && axis >= 0 && axis < 3) {
          out.accel_mps2[axis] = number(value, ok);
          out.has_accel = true;
        } else if (key == "temp" || key == "temperature") {
          out.temp_c = number(value, ok);
        }
      }
      if (gyro == 0 && lower(line).find("gyrox:") == std::string::npos) return LineKind::banner;
      return ok && gyro == 3 ? LineKind::sample : LineKind::corrupt;
    }
    case StreamFormat::sparkfun: {
      int groups = 0;
      std::size_t at = 0;
      while ((at = line.find('[', at)) != std::string_view::npos) {
        const std::size_t close = line.find(']', at);
        const std::size_t paren = line.rfind('(', at);
        const std::size_t paren_end = paren == std::string_view::npos ? paren : line.find(')', paren);
        if (close == std::string_view::npos || paren_end == std::string_view::npos || paren_end > at)
          return LineKind::corrupt;
        const std::string unit = lower(trim(line.substr(paren + 1, paren_end - paren - 1)));
        std::string_view before = trim(line.substr(0, paren));
        const std::size_t word = before.find_last_of(" ,.");
        const std::string label = lower(word == std::string_view::npos ? before : before.substr(word + 1));
        const std::vector<std::string_view> v = tokens(line.substr(at + 1, close - at - 1), ",");
        at = close;
        if (label.rfind("gyr", 0) == 0 && v.size() == 3) {
          const double scale = unit == "rad/s" ? kDegPerRad : unit == "dps" || unit == "deg/s" ? 1.0 : 0.0;
          if (scale == 0) return LineKind::corrupt;
          for (int i = 0; i < 3; ++i) out.gyro_dps[i] = number(v[static_cast<std::size_t>(i)], ok) * scale;
          ++groups;
        } else if (label.rfind("acc", 0) == 0 && v.size() == 3) {
          const double scale = unit == "mg"                        ? kStandardGravity / 1000
                               : unit == "g"                       ? kStandardGravity
                               : unit == "m/s^2" || unit == "m/s2" ? 1.0
                                                                   : 0.0;
          if (scale == 0) return LineKind::corrupt;
          for (int i = 0; i < 3; ++i) out.accel_mps2[i] = number(v[static_cast<std::size_t>(i)], ok) * scale;
          out.has_accel = true;
        } else if ((label.rfind("tmp", 0) == 0 || label.rfind("temp", 0) == 0) && v.size() == 1 && unit == "c") {
          out.temp_c = number(v[0], ok);
        }
      }
      if (groups == 0 && line.find('[') == std::string_view::npos) return LineKind::banner;
      return ok && groups == 1 ? LineKind::sample : LineKind::corrupt;
    }
    case StreamFormat::automatic:
      break;
  }
  return LineKind::banner;
}

LineKind LineParser::gyrocal_header(std::string_view line) {
  if (line.substr(0, kStreamTag.size()) != kStreamTag) return LineKind::banner;  // another comment
  const std::vector<std::string_view> t = tokens(line.substr(kStreamTag.size()), " \t");
  if (t.empty() || t[0] != "1")
    throw Error(fmt::format("a gyrocal stream of version '{}': this gyrocal reads version 1",
                            printable(t.empty() ? std::string_view() : t[0])));
  for (std::size_t k = 1; k < t.size(); ++k) {
    const std::size_t eq = t[k].find('=');
    if (eq == std::string_view::npos) continue;
    const std::string_view key = t[k].substr(0, eq);
    const std::optional<double> v = parse_finite(t[k].substr(eq + 1));
    declarations_.push_back(printable(t[k]));
    if (!v) continue;
    // A flag the user gave wins over the device's word.
    if (key == "lsb_per_dps" && *v > 0 && o_.lsb_per_dps == 0) o_.lsb_per_dps = *v;
    if (key == "lsb_per_g" && *v > 0 && o_.accel_lsb_per_g == 0) o_.accel_lsb_per_g = *v;
    if (key == "temp_lsb_per_c" && *v > 0 && o_.temp_lsb_per_c == 0) {
      o_.temp_lsb_per_c = *v;
      for (std::size_t j = 1; j < t.size(); ++j)
        if (t[j].substr(0, 14) == "temp_offset_c=")
          if (const std::optional<double> off = parse_finite(t[j].substr(14))) o_.temp_offset_c = *off;
    }
    if (key == "odr_hz" && *v > 0) declared_rate_hz_ = *v;
  }
  need_counts_scales(StreamFormat::gyrocal);
  return LineKind::header;
}

// The counts formats: gyrocal's (t_us,seq,gx,gy,gz,ax,ay,az,temp) when tagged, else ax..gz.
LineKind LineParser::counts_line(std::string_view line, char separator, bool tagged, LiveSample& out) {
  const std::vector<std::string_view> t = tokens(line, std::string_view(&separator, 1));
  const std::size_t want = tagged ? 9 : 6;
  if (t.size() != want || !std::all_of(t.begin(), t.end(), integer)) return LineKind::corrupt;
  bool ok = true;
  std::size_t at = 0;
  if (tagged) {
    double t_us = number(t[0], ok);
    if (t_us < 0) return LineKind::corrupt;
    if (last_t_us_ >= 0 && t_us + 2147483648.0 < last_t_us_) t_wraps_us_ += 4294967296.0;  // 32-bit micros()
    last_t_us_ = t_us;
    out.t_s = (t_us + t_wraps_us_) * 1e-6;
    // A sequence number is a counter, read exactly: a negative one or one past 64 bits is none,
    // and the line is corrupt.
    std::string_view digits = t[1];
    if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
    const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), out.seq);
    if (ec != std::errc() || end != digits.data() + digits.size() || out.seq < 0) return LineKind::corrupt;
    at = 2;
  }
  need_counts_scales(format_);
  const double g = kStandardGravity / o_.accel_lsb_per_g;
  if (tagged) {
    for (int i = 0; i < 3; ++i) out.gyro_dps[i] = number(t[at + static_cast<std::size_t>(i)], ok) / o_.lsb_per_dps;
    for (int i = 0; i < 3; ++i) out.accel_mps2[i] = number(t[at + 3 + static_cast<std::size_t>(i)], ok) * g;
    const double temp = number(t[8], ok);
    if (o_.temp_lsb_per_c > 0) out.temp_c = temp / o_.temp_lsb_per_c + o_.temp_offset_c;
  } else {
    for (int i = 0; i < 3; ++i) out.accel_mps2[i] = number(t[static_cast<std::size_t>(i)], ok) * g;
    for (int i = 0; i < 3; ++i) out.gyro_dps[i] = number(t[3 + static_cast<std::size_t>(i)], ok) / o_.lsb_per_dps;
  }
  out.has_accel = true;
  return ok ? LineKind::sample : LineKind::corrupt;
}

LineKind LineParser::csv_line(std::string_view line, LiveSample& out) {
  const std::vector<std::string_view> t = tokens(line, ",");
  if (!all_numbers(t)) {
    if (!columns_.empty() || std::find(t.begin(), t.end(), "gx") == t.end())
      return starts_like_data(line) ? LineKind::corrupt : LineKind::banner;
    columns_.clear();
    for (std::string_view c : t) columns_.push_back(lower(c));
    return LineKind::header;
  }
  if (columns_.empty() || t.size() != columns_.size()) {
    if (columns_.empty()) ++unnamed_;
    return columns_.empty() ? LineKind::banner : LineKind::corrupt;
  }
  bool ok = true;
  const double per_g = o_.accel_lsb_per_g > 0 ? kStandardGravity / o_.accel_lsb_per_g : 1.0;
  for (std::size_t k = 0; k < t.size(); ++k) {
    const std::string& c = columns_[k];
    const double v = number(t[k], ok);
    if (c == "t") out.t_s = v;
    if (c.size() == 2 && c[0] == 'g' && c[1] >= 'x' && c[1] <= 'z')
      out.gyro_dps[c[1] - 'x'] = o_.lsb_per_dps > 0 ? v / o_.lsb_per_dps : v;
    if (c.size() == 2 && c[0] == 'a' && c[1] >= 'x' && c[1] <= 'z') {
      out.accel_mps2[c[1] - 'x'] = v * per_g;
      out.has_accel = true;
    }
    if (c == "temp") out.temp_c = o_.temp_lsb_per_c > 0 ? v / o_.temp_lsb_per_c + o_.temp_offset_c : v;
  }
  return ok ? LineKind::sample : LineKind::corrupt;
}

}  // namespace gyrocal
