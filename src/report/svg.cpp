// Inline SVG plots (include/gyrocal/report/svg.hpp).
#include "gyrocal/report/svg.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <utility>

namespace gyrocal::svg {

namespace {

// Okabe and Ito (2008), ordered for a white page: blue, vermillion, bluish green, reddish purple,
// orange, sky blue, black, yellow.
constexpr std::array<const char*, 8> kColours{"#0072B2", "#D55E00", "#009E73", "#CC79A7",
                                              "#E69F00", "#56B4E9", "#000000", "#F0E442"};
constexpr std::array<const char*, 8> kDashes{"", "7 3", "2 2", "9 3 2 3", "4 2", "1 3", "12 4", "5 2 1 2"};

const char* colour(int style) { return kColours[static_cast<std::size_t>(style) % kColours.size()]; }
const char* dash(int style) { return kDashes[static_cast<std::size_t>(style) % kDashes.size()]; }

// A point marker: circle, square, triangle, diamond by series.
std::string marker(int style, double x, double y) {
  const char* c = colour(style);
  switch (style % 4) {
    case 0:
      return fmt::format("<circle cx=\"{:.1f}\" cy=\"{:.1f}\" r=\"3\" fill=\"{}\"/>", x, y, c);
    case 1:
      return fmt::format("<rect x=\"{:.1f}\" y=\"{:.1f}\" width=\"6\" height=\"6\" fill=\"{}\"/>", x - 3, y - 3, c);
    case 2:
      return fmt::format("<path d=\"M{:.1f} {:.1f}l3.5 6h-7z\" fill=\"{}\"/>", x, y - 3.5, c);
    default:
      return fmt::format("<path d=\"M{:.1f} {:.1f}l3.5 3.5l-3.5 3.5l-3.5 -3.5z\" fill=\"{}\"/>", x, y - 3.5, c);
  }
}

struct Range {
  double lo = std::numeric_limits<double>::infinity(), hi = -std::numeric_limits<double>::infinity();
  void add(double v, Scale s) {
    if (!std::isfinite(v) || (s == Scale::log10 && !(v > 0))) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  bool empty() const { return !(lo <= hi); }
};

// The axis' limits and ticks from the data's range.
struct Mapped {
  Scale scale;
  double lo, hi;
  std::vector<double> ticks;
  double step = 0;
  double unit(double v) const {  // 0 at lo, 1 at hi
    if (scale == Scale::log10) return (std::log10(v) - std::log10(lo)) / (std::log10(hi) - std::log10(lo));
    return (v - lo) / (hi - lo);
  }
};

Mapped map_axis(const Axis& a, Range r) {
  Mapped m{a.scale, 0, 1, {}, 0};
  if (r.empty()) r = a.scale == Scale::log10 ? Range{1, 10} : Range{0, 1};
  if (a.min) r.lo = *a.min;
  if (a.max) r.hi = *a.max;
  if (a.scale == Scale::log10) {
    m.lo = a.min ? r.lo : std::pow(10.0, std::floor(std::log10(r.lo)));
    m.hi = a.max ? r.hi : std::pow(10.0, std::ceil(std::log10(r.hi)));
    if (!(m.hi > m.lo)) m.hi = m.lo * 10;
    m.ticks = log_ticks(m.lo, m.hi);
    return m;
  }
  if (!(r.hi > r.lo)) {
    const double pad = r.lo == 0 ? 1 : std::abs(r.lo) * 0.1;
    r.lo -= pad;
    r.hi += pad;
  }
  std::vector<double> t = nice_ticks(r.lo, r.hi);
  m.step = t.size() > 1 ? t[1] - t[0] : (r.hi - r.lo);
  m.lo = a.min ? r.lo : std::floor(r.lo / m.step + 1e-9) * m.step;
  m.hi = a.max ? r.hi : std::ceil(r.hi / m.step - 1e-9) * m.step;
  m.ticks = nice_ticks(m.lo, m.hi);
  return m;
}

}  // namespace

std::vector<double> nice_ticks(double lo, double hi, int target) {
  std::vector<double> out;
  if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo) || target < 1) return out;
  const double raw = (hi - lo) / target;
  const double mag = std::pow(10.0, std::floor(std::log10(raw)));
  const double norm = raw / mag;
  const double step = (norm < 1.5 ? 1 : norm < 3 ? 2 : norm < 7 ? 5 : 10) * mag;
  for (double k = std::ceil(lo / step - 1e-9); k * step <= hi + step * 1e-9 && out.size() < 100; ++k)
    out.push_back(std::abs(k * step) < step * 1e-9 ? 0.0 : k * step);
  return out;
}

std::vector<double> log_ticks(double lo, double hi) {
  std::vector<double> out;
  if (!(lo > 0) || !(hi > lo) || !std::isfinite(hi)) return out;
  const int first = static_cast<int>(std::ceil(std::log10(lo) - 1e-9));
  const int last = static_cast<int>(std::floor(std::log10(hi) + 1e-9));
  const bool few = last - first < 3;
  for (int e = first - 1; e <= last && out.size() < 100; ++e)
    for (double m : {1.0, 2.0, 5.0}) {
      if (m != 1 && !few) continue;
      const double v = m * std::pow(10.0, e);
      if (v >= lo * (1 - 1e-9) && v <= hi * (1 + 1e-9)) out.push_back(v);
    }
  return out;
}

std::string tick_label(double value, double step) {
  if (value == 0) return "0";
  if (step > 0) {
    const int decimals = std::max(0, static_cast<int>(-std::floor(std::log10(step) + 1e-9)));
    if (std::abs(value) >= 1e-4 && std::abs(value) < 1e7) return fmt::format("{:.{}f}", value, decimals);
  }
  return fmt::format("{:g}", value);
}

std::string escape(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const auto c = static_cast<unsigned char>(text[i]);
    if (c == '&')
      out += "&amp;";
    else if (c == '<')
      out += "&lt;";
    else if (c == '>')
      out += "&gt;";
    else if (c == '"')
      out += "&quot;";
    else if (c == '\'')
      out += "&#39;";
    else if (c < 0x20 && c != '\n' && c != '\t')
      out += ' ';
    else if (c < 0x80)
      out += static_cast<char>(c);
    else {
      // a UTF-8 sequence kept whole, anything else replaced
      const std::size_t n = c >= 0xF0 && c < 0xF5 ? 4 : c >= 0xE0 ? 3 : c >= 0xC2 && c < 0xE0 ? 2 : 0;
      bool ok = n > 0 && i + n <= text.size();
      for (std::size_t k = 1; ok && k < n; ++k) ok = (static_cast<unsigned char>(text[i + k]) & 0xC0) == 0x80;
      if (ok) {
        out.append(text.substr(i, n));
        i += n - 1;
      } else {
        out += "\xEF\xBF\xBD";
      }
    }
  }
  return out;
}

Plot::Plot(std::string title, std::string description, Axis x, Axis y)
    : title_(std::move(title)), description_(std::move(description)), x_(std::move(x)), y_(std::move(y)) {}

void Plot::line(std::string label, const std::vector<double>& x, const std::vector<double>& y, int series) {
  series_.push_back({Kind::line, std::move(label), x, y, {}, {}, series});
  series_.back().y.resize(std::min(x.size(), y.size()));
  series_.back().x.resize(series_.back().y.size());
}

void Plot::points(std::string label,
                  const std::vector<double>& x,
                  const std::vector<double>& y,
                  int series,
                  const std::vector<double>& y_error) {
  Series s{Kind::points, std::move(label), x, y, {}, {}, series};
  const std::size_t n = std::min(x.size(), y.size());
  s.x.resize(n);
  s.y.resize(n);
  if (y_error.size() >= n)
    for (std::size_t i = 0; i < n; ++i) {
      s.lo.push_back(y[i] - y_error[i]);
      s.hi.push_back(y[i] + y_error[i]);
    }
  series_.push_back(std::move(s));
}

void Plot::band(std::string label,
                const std::vector<double>& x,
                const std::vector<double>& lo,
                const std::vector<double>& hi,
                int series) {
  const std::size_t n = std::min({x.size(), lo.size(), hi.size()});
  Series s{Kind::band, std::move(label), x, {}, lo, hi, series};
  s.x.resize(n);
  s.lo.resize(n);
  s.hi.resize(n);
  series_.push_back(std::move(s));
}

void Plot::span(double x0, double x1, std::string label) {
  spans_.emplace_back(x0, x1);
  span_label_ = std::move(label);
}

std::string Plot::render(int width, int height) const {
  constexpr double left = 74, right = 16, top = 34, bottom = 48;
  const std::size_t entries = series_.size() + (spans_.empty() ? 0 : 1);
  const int legend_rows = static_cast<int>((entries + 2) / 3);
  const double full_h = height + legend_rows * 18.0 + 6;
  const double pw = width - left - right, ph = height - top - bottom;
  Range rx, ry;
  for (const Series& s : series_) {
    for (double v : s.x) rx.add(v, x_.scale);
    for (double v : s.y) ry.add(v, y_.scale);
    for (double v : s.lo) ry.add(v, y_.scale);
    for (double v : s.hi) ry.add(v, y_.scale);
  }
  for (const auto& [a, b] : spans_) rx.add(a, x_.scale), rx.add(b, x_.scale);
  const Mapped mx = map_axis(x_, rx), my = map_axis(y_, ry);
  const auto px = [&](double v) { return left + std::clamp(mx.unit(v), -0.02, 1.02) * pw; };
  const auto py = [&](double v) { return top + (1 - std::clamp(my.unit(v), -0.02, 1.02)) * ph; };
  const auto usable = [&](double x, double y) {
    return std::isfinite(x) && std::isfinite(y) && (x_.scale == Scale::linear || x > 0) &&
           (y_.scale == Scale::linear || y > 0);
  };
  std::string o = fmt::format(
      "<svg xmlns=\"http://www.w3.org/2000/svg\" viewBox=\"0 0 {} {:g}\" role=\"img\" class=\"plot\">"
      "<title>{}</title><desc>{}</desc>",
      width, full_h, escape(title_), escape(description_));
  o += fmt::format("<text x=\"{:g}\" y=\"20\" class=\"pt\" text-anchor=\"middle\">{}</text>", width / 2.0,
                   escape(title_));
  for (const auto& [a, b] : spans_)
    o += fmt::format("<rect x=\"{:.1f}\" y=\"{:g}\" width=\"{:.1f}\" height=\"{:g}\" fill=\"#999\" opacity=\"0.22\"/>",
                     px(a), top, std::max(0.5, px(b) - px(a)), ph);
  // grid, ticks and their labels
  for (double t : mx.ticks)
    o += fmt::format(
        "<line x1=\"{0:.1f}\" y1=\"{1:g}\" x2=\"{0:.1f}\" y2=\"{2:g}\" class=\"g\"/><text x=\"{0:.1f}\" y=\"{3:g}\" "
        "text-anchor=\"middle\">{4}</text>",
        px(t), top, top + ph, top + ph + 16,
        escape(x_.scale == Scale::log10 ? fmt::format("{:g}", t) : tick_label(t, mx.step)));
  for (double t : my.ticks)
    o += fmt::format(
        "<line x1=\"{0:g}\" y1=\"{1:.1f}\" x2=\"{2:g}\" y2=\"{1:.1f}\" class=\"g\"/><text x=\"{3:g}\" y=\"{4:.1f}\" "
        "text-anchor=\"end\">{5}</text>",
        left, py(t), left + pw, left - 6, py(t) + 4,
        escape(y_.scale == Scale::log10 ? fmt::format("{:g}", t) : tick_label(t, my.step)));
  o += fmt::format("<rect x=\"{:g}\" y=\"{:g}\" width=\"{:g}\" height=\"{:g}\" class=\"f\"/>", left, top, pw, ph);
  o += fmt::format("<text x=\"{:g}\" y=\"{:g}\" text-anchor=\"middle\">{}</text>", left + pw / 2, top + ph + 36,
                   escape(x_.label));
  o += fmt::format("<text transform=\"translate(16 {:g}) rotate(-90)\" text-anchor=\"middle\">{}</text>", top + ph / 2,
                   escape(y_.label));
  for (const Series& s : series_) {
    const char* c = colour(s.style);
    if (s.kind == Kind::band) {
      std::string d;
      for (std::size_t i = 0; i < s.x.size(); ++i)
        if (usable(s.x[i], s.lo[i]))
          d += fmt::format("{}{:.1f} {:.1f}", d.empty() ? "M" : "L", px(s.x[i]), py(s.lo[i]));
      for (std::size_t i = s.x.size(); i-- > 0;)
        if (usable(s.x[i], s.hi[i])) d += fmt::format("L{:.1f} {:.1f}", px(s.x[i]), py(s.hi[i]));
      if (!d.empty()) o += fmt::format("<path d=\"{}Z\" fill=\"{}\" opacity=\"0.25\"/>", d, c);
      continue;
    }
    if (s.kind == Kind::points) {
      for (std::size_t i = 0; i < s.x.size(); ++i) {
        if (!usable(s.x[i], s.y[i])) continue;
        if (!s.lo.empty() && usable(s.x[i], s.lo[i]) && usable(s.x[i], s.hi[i]))
          o += fmt::format(
              "<path d=\"M{0:.1f} {1:.1f}V{2:.1f}M{3:.1f} {1:.1f}h6M{3:.1f} {2:.1f}h6\" stroke=\"{4}\" fill=\"none\"/>",
              px(s.x[i]), py(s.lo[i]), py(s.hi[i]), px(s.x[i]) - 3, c);
        o += marker(s.style, px(s.x[i]), py(s.y[i]));
      }
      continue;
    }
    // a line: every sample, or its envelope per pixel column when there are many
    std::string d;
    const std::size_t n = s.x.size();
    const auto columns = static_cast<std::size_t>(pw);
    if (n > 2 * columns) {
      std::vector<std::pair<double, double>> env(
          columns, {std::numeric_limits<double>::infinity(), -std::numeric_limits<double>::infinity()});
      for (std::size_t i = 0; i < n; ++i) {
        if (!usable(s.x[i], s.y[i])) continue;
        const auto col = static_cast<std::size_t>(std::clamp(mx.unit(s.x[i]), 0.0, 1.0) * (columns - 1));
        env[col].first = std::min(env[col].first, s.y[i]);
        env[col].second = std::max(env[col].second, s.y[i]);
      }
      for (std::size_t col = 0; col < columns; ++col) {
        if (env[col].first > env[col].second) continue;
        const double x = left + (static_cast<double>(col) + 0.5) * pw / static_cast<double>(columns);
        d += fmt::format("{}{:.1f} {:.1f}", d.empty() ? "M" : "L", x, py(env[col].first));
        if (env[col].second > env[col].first) d += fmt::format("V{:.1f}", py(env[col].second));
      }
    } else {
      for (std::size_t i = 0; i < n; ++i)
        if (usable(s.x[i], s.y[i])) d += fmt::format("{}{:.1f} {:.1f}", d.empty() ? "M" : "L", px(s.x[i]), py(s.y[i]));
    }
    if (!d.empty())
      o += fmt::format("<path d=\"{}\" stroke=\"{}\" fill=\"none\" stroke-width=\"1.5\"{}/>", d, c,
                       *dash(s.style) ? fmt::format(" stroke-dasharray=\"{}\"", dash(s.style)) : "");
  }
  // the legend, three entries a row below the plot
  std::size_t k = 0;
  const auto entry = [&](const std::string& sample, const std::string& label) {
    const double x = left + static_cast<double>(k % 3) * pw / 3, y = height + 4 + static_cast<double>(k / 3) * 18.0;
    o += fmt::format("<g transform=\"translate({:.1f} {:.1f})\">{}<text x=\"30\" y=\"4\">{}</text></g>", x, y, sample,
                     escape(label));
    ++k;
  };
  for (const Series& s : series_) {
    const char* c = colour(s.style);
    if (s.kind == Kind::line)
      entry(fmt::format("<path d=\"M0 0h24\" stroke=\"{}\" stroke-width=\"2\"{}/>", c,
                        *dash(s.style) ? fmt::format(" stroke-dasharray=\"{}\"", dash(s.style)) : ""),
            s.label);
    else if (s.kind == Kind::band)
      entry(fmt::format("<rect x=\"0\" y=\"-5\" width=\"24\" height=\"10\" fill=\"{}\" opacity=\"0.25\"/>", c),
            s.label);
    else
      entry(marker(s.style, 12, 0), s.label);
  }
  if (!spans_.empty())
    entry("<rect x=\"0\" y=\"-5\" width=\"24\" height=\"10\" fill=\"#999\" opacity=\"0.22\"/>", span_label_);
  o += "</svg>";
  return o;
}

}  // namespace gyrocal::svg
