// Plots as inline SVG, drawn by gyrocal itself for its HTML reports (report/html.hpp): axes with
// 1-2-5 ticks, linear or log-log, lines, points with error bars, bands, shaded spans and a legend.
//
// Made for people and for printing:
// - the series' colours are the Okabe-Ito palette (Okabe and Ito 2008, "Color Universal Design"),
//   told apart by colour-blind readers, and each series also has its own dash pattern and marker;
// - every plot carries an SVG <title> and <desc>, and its axis labels carry their units;
// - a line longer than twice the plot's width in pixels is drawn as the envelope of its samples,
//   their minimum and maximum in each pixel column, so a million-sample log stays a few kB and
//   still shows every excursion.
// The output is deterministic: the same plot gives the same bytes.
#pragma once

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace gyrocal::svg {

enum class Scale { linear, log10 };

struct Axis {
  Axis(std::string label_with_unit, Scale axis_scale = Scale::linear)  // NOLINT(google-explicit-constructor)
      : label(std::move(label_with_unit)), scale(axis_scale) {}
  std::string label;  // with its unit: "rate (deg/s)"
  Scale scale = Scale::linear;
  std::optional<double> min, max;  // fixed limits; otherwise the data's, rounded to ticks
};

// Round numbers from lo to hi, about `target` of them, each 1, 2 or 5 times a power of ten.
std::vector<double> nice_ticks(double lo, double hi, int target = 6);
// The powers of ten from lo to hi (lo, hi > 0), and 2 and 5 times them when there are few.
std::vector<double> log_ticks(double lo, double hi);
// A tick's text: the shortest of %g-style forms that tells neighbouring ticks apart.
std::string tick_label(double value, double step);
// Text for an SVG or HTML element or attribute: & < > " ' escaped; bytes that are not UTF-8 and
// control characters replaced.
std::string escape(std::string_view text);

class Plot {
 public:
  Plot(std::string title, std::string description, Axis x, Axis y);

  // series: the index that picks colour, dash and marker (0 to 7, then again).
  void line(std::string label, const std::vector<double>& x, const std::vector<double>& y, int series);
  void points(std::string label,
              const std::vector<double>& x,
              const std::vector<double>& y,
              int series,
              const std::vector<double>& y_error = {});  // +-, drawn as bars; empty: none
  void band(std::string label,
            const std::vector<double>& x,
            const std::vector<double>& lo,
            const std::vector<double>& hi,
            int series);
  // A shaded stretch of x (a rest of a hand-held session); the label names them in the legend.
  void span(double x0, double x1, std::string label);

  std::size_t series_count() const { return series_.size(); }
  // The SVG element, width x height pixels (its viewBox; it scales to its container).
  std::string render(int width = 720, int height = 360) const;

 private:
  enum class Kind { line, points, band };
  struct Series {
    Kind kind;
    std::string label;
    std::vector<double> x, y, lo, hi;  // points: lo/hi are y -+ error; band: lo, hi
    int style;
  };
  std::string title_, description_;
  Axis x_, y_;
  std::vector<Series> series_;
  std::vector<std::pair<double, double>> spans_;
  std::string span_label_;
};

}  // namespace gyrocal::svg
