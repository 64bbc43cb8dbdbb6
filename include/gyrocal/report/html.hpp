// One self-contained HTML page (gyrocal report): sections with a table of contents, real HTML
// tables, inline SVG plots (report/svg.hpp) and notes. Nothing is loaded from anywhere: the
// page's Content-Security-Policy forbids every load, and its one style sheet is allowed by its
// SHA-256 alone. It reads on a phone (the tables scroll, the plots scale) and prints on A4 or
// Letter. The same content gives the same bytes; the caller's `generated` line (the time) is the
// only other text.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "gyrocal/report/svg.hpp"

namespace gyrocal {

// A table cell: its text, and for a number the number itself (data-value="..." in the shortest
// form that reads back to the same double, for a program that checks the page).
struct HtmlCell {
  std::string text;
  std::optional<double> value;
};
HtmlCell number_cell(double value, int significant = 6);
HtmlCell text_cell(std::string text);

struct HtmlTable {
  std::string caption;
  std::vector<std::string> header;
  std::vector<std::vector<HtmlCell>> rows;
  std::string id;  // optional: data-table="id", for a program that checks the page
};

class HtmlReport {
 public:
  explicit HtmlReport(std::string title);
  // Starts a section; its title goes into the table of contents.
  void section(const std::string& id, const std::string& title);
  void paragraph(const std::string& text);
  void warning(const std::string& text);
  void table(const HtmlTable& table);
  void plot(const svg::Plot& plot, const std::string& caption, int width = 720, int height = 360);
  // Preformatted text (a command line, a model's summary).
  void code(const std::string& text);
  std::size_t plots() const { return plots_; }
  std::size_t tables() const { return tables_; }
  std::string render(const std::string& generated) const;

 private:
  std::string title_;
  std::vector<std::pair<std::string, std::string>> toc_;
  std::string body_;
  bool open_ = false;
  std::size_t plots_ = 0, tables_ = 0;
};

}  // namespace gyrocal
